"""What a run's progress bars leave in a log: plain lines (no carriage return, no cursor movement),
a final count equal to the total (the scan's, the training's), and a training's ``best`` in the
problem's order, equal to the best the last line reports."""

from __future__ import annotations

import io
import json
import re
import sys
from pathlib import Path

from helpers import ENV, TRAIN_QUICK, entry_process

from uavrl.core.progress import LogBar, progress_bar

ROOT = Path(__file__).resolve().parent.parent


def run_logged(entry: str, args: list[str], tmp_path: Path, timeout: float = 300) -> tuple[int, str, str]:
    """``python -m uavrl.<entry>`` with stderr to a file (a log, not a terminal): exit, stdout, stderr."""
    log = tmp_path / f"{entry}.log"
    with log.open("w") as err:
        p = entry_process(entry, *args, cwd=tmp_path, env={**ENV, "PYTHONPATH": str(ROOT)}, timeout=timeout, stderr=err)
    return p.returncode, p.stdout, log.read_text()


def assert_plain(text: str) -> None:
    assert "\x1b[" not in text and "\r" not in text, repr(text[-2000:])


def bar_lines(log: str, desc: str) -> list[tuple[int, int, str]]:
    """The lines of the bar named ``desc``: (count, total, what follows the rate)."""
    pattern = re.compile(rf"^{re.escape(desc)}: +\d+% (\d+)/(\d+) \[[^,\]]*, [^,\]]*(?:, (.*))?\]$")
    return [(int(m.group(1)), int(m.group(2)), m.group(3) or "") for m in map(pattern.match, log.splitlines()) if m]


def test_nested_bars_in_a_log_are_plain_lines_with_their_final_counts(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_bar(total=3, desc="outer", unit="cell") as outer:
        for _ in range(3):
            with progress_bar(total=5, desc="inner", unit="design", leave=False) as inner:
                assert isinstance(inner, LogBar)
                for _ in range(5):
                    inner.update(1)
                inner.set_postfix_str("best 1 W")  # an explicit refresh: within LOG_EVERY_S, no line
            outer.update(1)
    text = err.getvalue()
    assert_plain(text)
    inner_lines, outer_lines = bar_lines(text, "inner"), bar_lines(text, "outer")
    # each bar: its first line (0 of its total) and its final count, nothing between (under 30 s)
    assert [(n, t) for n, t, _ in outer_lines] == [(0, 3), (3, 3)]
    assert [(n, t) for n, t, _ in inner_lines] == [(0, 5), (5, 5)] * 3
    assert all(post == "best 1 W" for n, _, post in inner_lines if n == 5)
    assert len(text.splitlines()) == len(inner_lines) + len(outer_lines)


def test_a_redirected_scan_logs_plain_lines_and_its_bar_ends_at_its_total(tmp_path):
    """The scan's total is what it evaluates: the coarse grid (only the family's feasible designs,
    a <= b for the oval) and the refinement's zoomed grids (clipped by the box and merged)."""
    out = tmp_path / "scan"
    code, stdout, log = run_logged(
        "scan",
        [
            "problem=P1",
            "curve=oval",
            "env.grid_n=11",
            "env.dt=10",
            "coverage.grid_n=11",
            "coverage.dt=10",
            "scan.n=6",
            "scan.zoom_n=5",
            "scan.zoom_levels=2",
            "scan.validate=4",
            "scan.refine_top=2",
            "scan.polish_top=0",
            "figures=false",
            f"hydra.run.dir={out}",
        ],
        tmp_path,
    )
    assert code == 0, log[-3000:]
    assert_plain(log)
    assert_plain(stdout)
    lines = bar_lines(log, "scan P1/oval")
    assert len(lines) >= 2, log
    n, total, _ = lines[-1]
    res = json.loads((out / "result.json").read_text())
    assert n == total == res["evaluations"]  # 100 %, of the evaluations the scan really did
    assert res["evaluations"] < 6**2 + 2 * 2 * 2 * 5**2  # a <= b drops some coarse designs: the old total


TRAIN = [*TRAIN_QUICK, "logger=none", "figures=false"]


def test_a_redirected_training_ends_its_bar_at_the_frames_collected_with_the_last_lines_best(tmp_path):
    out = tmp_path / "train"
    code, stdout, log = run_logged("train", ["problem=P4", "curve=spiral", *TRAIN, f"hydra.run.dir={out}"], tmp_path)
    assert code == 0, log[-3000:]
    assert_plain(log)
    assert_plain(stdout)  # (TorchRL's INFO lines are coloured: kept off)
    assert "divisible" not in log, log  # TorchRL's warning: the total is whole batches
    n, total, best = bar_lines(log, "P4/spiral/td3")[-1]
    res = json.loads((out / "result.json").read_text())
    assert n == total == res["frames"] == 128
    last = stdout.strip().splitlines()[-1]
    _, _, objective, feasible, least = res["trace"][-1]  # the tracker's best at the search resolution
    if feasible:
        assert best == f"best {objective:.5g} W", (best, res["trace"][-1])
    else:  # P4 ranks T_max first until a design meets the cap: the last line's least worst T_max
        assert best == f"none under the cap yet: least worst T_max {least:.4g} s (T_th 1 s)", best
        assert f"least worst T_max reached while searching: {least:.4g} s" in last, last


def test_the_best_so_far_follows_the_problems_order():
    """P4 ranks designs over the cap by worst T_max, then the feasible by power: the best's words
    name the number it is ranked on, which never gets worse (the power of the closest design may)."""
    import torch

    from uavrl.problems import BestTracker, MinPowerOutageCap, OutageCapConfig

    tracker = BestTracker(MinPowerOutageCap(OutageCapConfig(t_th=1.0)))
    seen = []
    for tmax, power in [(50.0, 100.0), (40.0, 300.0), (45.0, 50.0), (1.0, 500.0), (0.5, 400.0), (0.0, 450.0)]:
        t, w = torch.tensor([tmax], dtype=torch.float64), torch.tensor([power], dtype=torch.float64)
        tracker.update(
            torch.tensor([[tmax, power]], dtype=torch.float64),
            {
                "objective": w,
                "feasible": t <= 1.0,
                "avg_power_w": w,
                "tmax_worst_s": t,
                "violations": (t > 1.0).to(torch.float64),
            },
        )
        seen.append(tracker.best_words())
    over = "none under the cap yet: least worst T_max {} s (T_th 1 s)"
    assert seen == [over.format(50), over.format(40), over.format(40), "best 500 W", "best 400 W", "best 400 W"]
