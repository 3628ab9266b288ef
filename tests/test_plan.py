"""The fleet planner (uavrl.plan): cells to scenarios, the answers per cap, the fewest UAVs, the
certified cells, refusals, a tiny plan end to end with resume, and the quick preset (slow)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import entry_process, refused

from uavrl.core.errors import ConfigError
from uavrl.physics import Scenario
from uavrl.plan.assemble import answer, cell_fault, fewest_uavs
from uavrl.plan.settings import CellSettings

ROOT = Path(__file__).resolve().parents[1]
FLOOR = 99.83961456006172
TINY = [
    "plan.families=[oval,spiral]",  # the dense fronts' counts below; the rings: tests/test_rings.py
    "plan.uavs=[3]",
    "plan.requirements=[0.1]",
    "plan.channels=[0,1]",
    "plan.caps=[0,100]",
    "pareto.n=5",
    "env.grid_n=11",
    "env.dt=5",
    "coverage.grid_n=21",
    "coverage.dt=2",
]


def plan(*args: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m uavrl.plan args`` as a process of its own (:func:`helpers.entry_process`)."""
    return entry_process("plan", *args, cwd=cwd, timeout=timeout)


# ---- a cell's scenario ----------------------------------------------------------------------------
def scenario_of(cell: CellSettings) -> Scenario:
    return Scenario(**cell.scenario_values())


def test_channel_counts_assign_uav_i_to_channel_i_mod_k():
    assert CellSettings(N=5, channels=0).scenario_values()["channels"] is None
    assert CellSettings(N=5, channels=5).scenario_values()["channels"] is None  # K = N: each its own
    assert CellSettings(N=5, channels=2).scenario_values()["channels"] == [0, 1, 0, 1, 0]
    assert CellSettings(N=5, channels=1).scenario_values()["channels"] == [0, 0, 0, 0, 0]
    with pytest.raises(ConfigError, match="at most as many channels as UAVs"):
        CellSettings(N=2, channels=3)


def test_rate_mode_sets_the_rate_and_gamma_k():
    # r bit/s/Hz of the band: with K = N own channels gamma = 2^(r N) - 1, with K channels 2^(r K) - 1
    r = 0.25
    own = scenario_of(CellSettings(N=4, mode="rate", requirement=r, channels=0))
    assert own.rate_bits == pytest.approx(r, rel=1e-12)
    assert own.gamma_eff == pytest.approx(2.0 ** (r * 4) - 1.0, rel=1e-12)
    shared = scenario_of(CellSettings(N=4, mode="rate", requirement=r, channels=2))
    assert shared.n_channels == 2 and shared.gamma_eff == pytest.approx(2.0 ** (r * 2) - 1.0, rel=1e-12)
    snr = scenario_of(CellSettings(N=4, mode="snr", requirement=3.0, channels=2))
    assert snr.gamma_eff == pytest.approx(10**0.3, rel=1e-12)  # snr mode: the threshold whatever K
    with pytest.raises(ConfigError, match=r"^cell.requirement=0 is out of range: allowed >= "):
        CellSettings(mode="rate", requirement=0.0)


# ---- answers from cells -----------------------------------------------------------------------------
def row(t: float | None, p: float | None, search_t: float = 0.0, x: float = 1.0) -> dict:
    return {
        "design": {"x": x},
        "search_tmax_s": search_t,
        "search_power_w": p or 0.0,
        "tmax_worst_s": t,
        "avg_power_w": p,
    }


def cell(rows: list[dict], impossible: bool = False, n: int = 5) -> dict:
    return {
        "cell": {"N": n, "mode": "snr", "requirement": 0.1, "channels": 0, "rho": 4000.0, "H": 100.0},
        "curve": "oval",
        "floor_w": FLOOR,
        "window_s": 1000.0,
        "validated": rows,
        "scenario": {"channels": None},
        "covering": {
            "tmax_zero_impossible": impossible,
            "static_cover": "impossible" if impossible else "possible",
            "statement": "cannot cover" if impossible else "can cover",
        },
    }


def test_the_answer_is_the_least_validated_power_within_the_cap_over_every_family():
    a = cell([row(0.0, 300.0), row(10.0, 150.0), row(30.0, 120.0)])
    b = cell([row(10.0, 140.0), row(40.0, 101.0)])
    got = answer({"a": a, "b": b}, 10.0)  # T_max == cap meets it
    assert got["status"] == "found" and got["family"] == "b" and got["avg_power_w"] == 140.0
    assert got["tmax_worst_s"] == 10.0
    assert got["gap_to_floor_w"] == pytest.approx(140.0 - FLOOR)
    assert got["gap_to_floor_pct"] == pytest.approx(100.0 * (140.0 - FLOOR) / FLOOR)
    assert answer({"a": a, "b": b}, 35.0)["avg_power_w"] == 120.0
    assert answer({"a": a, "b": b}, 9.999)["avg_power_w"] == 300.0
    assert answer({"a": a, "b": b}, 1000.0)["family"] == "b"


def test_a_design_within_the_flight_limits_answers_before_a_cheaper_one_outside_them():
    """Answers within the fixed-wing limits are preferred: 120 W within beats 101 W outside (the
    cheaper marked by nothing but its †); with none within, the least power outside answers; a design
    whose limits were not read (no envelope) ranks as within."""

    def flown(t: float, p: float, within: bool | None) -> dict:
        return {**row(t, p), "flight": None if within is None else {"within_limits": within}}

    a = cell([flown(0.0, 101.0, False), flown(0.0, 120.0, True)])
    b = cell([flown(0.0, 110.0, False)])
    got = answer({"a": a, "b": b}, 0.0)
    assert (got["family"], got["avg_power_w"], got["within_flight_limits"]) == ("a", 120.0, True)
    outside = answer({"a": cell([flown(0.0, 101.0, False)]), "b": b}, 0.0)
    assert (outside["avg_power_w"], outside["within_flight_limits"]) == (101.0, False)
    unknown = answer({"a": a, "b": cell([flown(0.0, 115.0, None)])}, 0.0)
    assert (unknown["family"], unknown["avg_power_w"]) == ("b", 115.0)


def test_only_the_report_resolution_answers_a_cap():
    # met at the search resolution (5 s) but not when validated (12 s): not an answer for 10 s
    c = cell([row(12.0, 110.0, search_t=5.0), row(8.0, 200.0, search_t=9.0), row(None, None), row(3.0, None)])
    got = answer({"a": c}, 10.0)
    assert got["status"] == "found" and got["avg_power_w"] == 200.0
    none = answer({"a": c}, 5.0)
    assert none == {"status": "not_found", "least_tmax_s": 8.0, "least_tmax_family": "a"}


def test_a_certified_cell_is_never_reported_as_a_search_result():
    # the bound excludes worst T_max = 0 over the cell: a grid that reads 0 does not make it an answer
    c = cell([row(0.0, 150.0), row(20.0, 110.0)], impossible=True)
    got = answer({"a": c}, 0.0)
    assert got["status"] == "certified_infeasible" and got["grid_reads_zero"] == ["a"]
    assert "avg_power_w" not in got and "family" not in got
    assert answer({"a": c}, 20.0)["status"] == "found"  # the bound says nothing about T_max > 0
    possible = cell([row(0.0, 150.0)], impossible=False)
    assert answer({"a": possible}, 0.0)["status"] == "found"
    assert answer({"a": cell([row(5.0, 150.0)])}, 0.0)["status"] == "not_found"


def test_a_family_that_has_not_run_leaves_the_answer_missing():
    c = cell([row(0.0, 150.0)])
    assert answer({"a": c, "b": None}, 0.0) == {"status": "missing", "families": ["b"]}
    assert answer({"a": cell([row(0.0, 150.0)], impossible=True), "b": None}, 0.0)["status"] == "certified_infeasible"


def test_fewest_uavs_and_the_certified_prefix():
    status = {1: "certified_infeasible", 2: "certified_infeasible", 3: "not_found", 4: "found", 5: "found"}
    rows = [{"N": n, "answer": {"status": s}} for n, s in status.items()]
    got = fewest_uavs(rows, (1, 2, 3, 4, 5))
    assert got == {"fewest": 4, "certified_infeasible_up_to": 2, "lower_bound": None, "exact": False, "complete": True}
    rows[2]["answer"]["status"] = "missing"
    assert fewest_uavs(rows, (1, 2, 3, 4, 5))["complete"] is False
    none = [{"N": n, "answer": {"status": "not_found"}} for n in (1, 2)]
    assert fewest_uavs(none, (1, 2)) == {
        "fewest": None,
        "certified_infeasible_up_to": None,
        "lower_bound": None,
        "exact": False,
        "complete": True,
    }


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda c: c["validated"][0].update(avg_power_w=FLOOR - 1.0), "below the level-flight floor"),
        (lambda c: c["validated"][0].update(avg_power_w=math.inf), "below the level-flight floor"),
        (lambda c: c["validated"][0].update(tmax_worst_s=1000.5), "outside [0, 1000]"),
        (lambda c: c["validated"][0].update(tmax_worst_s=-1.0), "outside [0, 1000]"),
        (lambda c: c.pop("covering"), "lacks or garbles"),
    ],
)
def test_impossible_numbers_in_a_cell_are_refused(edit, needle):
    c = cell([row(0.0, 150.0)])
    assert cell_fault(c) is None
    edit(c)
    assert needle in cell_fault(c)


def plan_facts():
    """The facts of the TINY plan's cells (uavrl.plan.__main__.facts_of), and its settings."""
    from uavrl.configuration.config import compose, settings
    from uavrl.plan.__main__ import facts_of
    from uavrl.plan.settings import PlanSettings

    s = settings(PlanSettings, compose("plan", TINY).plan, "plan")
    return facts_of(s, [a for a in TINY if not a.startswith("plan.")]), s


def oval_cell(**design: float) -> dict:
    """A cell.json of the TINY plan's oval family for N = 3 (own channels) that passes every check."""
    c = cell(
        [{**row(100.0, 150.0), "design": {"a": 2000.0, "b": 2025.0, "tau": 1000.0, **design}}], impossible=True, n=3
    )
    c["cell"]["assignment"] = ""
    return c


@pytest.mark.parametrize(
    "edit, needle",
    [
        # the cell's own floor, lowered with its power: consistent with itself, impossible for its scenario
        (
            lambda c: (c.update(floor_w=10.0), c["validated"][0].update(avg_power_w=50.0)),
            f"states floor_w=10.0 W but the scenario's level-flight floor is {FLOOR:.6g} W",
        ),
        (lambda c: c["validated"][0].update(avg_power_w=50.0), "below the level-flight floor 99.84 W"),
        (
            lambda c: (c.update(window_s=5000.0), c["validated"][0].update(tmax_worst_s=3000.0)),
            "states window_s=5000.0 s but the cell's coverage window is 1000 s",
        ),
        (lambda c: c["covering"].update(tmax_zero_impossible=False), "the scenario's covering bound says True"),
        (lambda c: c["validated"][0]["design"].update(tau=-100.0), "curve.tau=-100 is out of range: allowed > 0 (s)"),
        (lambda c: c["validated"][0]["design"].update(a=3000.0), "curve.a=3000 > curve.b=2025"),
        (lambda c: c["validated"][0].update(design={"k": 0.5, "zeta": 10.0, "tau": 1000.0}), "not one of curve=oval's"),
    ],
)
def test_a_cell_is_checked_against_its_scenario_and_family_not_its_own_statements(edit, needle):
    """cell_fault with the facts the plan computes for a cell (its scenario's floor, window and
    covering bound; its family's ranges) refuses what the cell's own statements would let through."""
    facts, _ = plan_facts()
    c = oval_cell()
    f = facts("oval_tau", c["cell"])
    assert f.floor_w == pytest.approx(FLOOR, rel=1e-12) and f.window_s == 1000.0 and f.tmax_zero_impossible
    assert facts("circle_tau", c["cell"]) is None  # a folder of no family of this plan: never reported
    assert facts("oval_tau", {**c["cell"], "N": 4}) is None  # nor a cell outside its grid
    assert cell_fault(c, f) is None
    edit(c)
    assert needle in cell_fault(c, f)


def test_a_tampered_cell_file_is_refused_with_one_line_naming_it_writing_nothing(tmp_path, capsys):
    """A cell.json claiming a floor of 10 W for its 50 W design (PLAN.md reported it '400 % above
    the floor'): refused before any job is validated or anything is written, naming the file."""
    from uavrl.plan.__main__ import main

    out = tmp_path / "plan"
    f = out / "cells" / "oval_tau" / "N3_K0_snr0.1_rho4000.0_H100.0" / "cell.json"
    f.parent.mkdir(parents=True)
    c = oval_cell()
    c.update(floor_w=10.0)
    c["validated"][0].update(avg_power_w=50.0)
    f.write_text(json.dumps(c))
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    code = main([f"plan.dir={out}", *TINY])
    refused((code, capsys.readouterr().err), "plan", f"cell file {f}: states floor_w=10.0 W")
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


# ---- the command line -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, needle",
    [
        (["plan.uavs=[0,2]"], "plan.uavs"),
        (["plan.uavs=[]"], "plan.uavs=[]"),
        (["plan.uavs=[2,2]"], "more than once"),
        (["plan.channels=[0,4]", "plan.uavs=[2,3]"], "K=4 channels exceed every fleet"),
        (["plan.families=[circle]"], "plan.families"),
        (["plan.requirement=rate", "plan.requirements=[0]"], "plan.requirements"),
        (["plan.caps=[-1]"], "plan.caps"),
        (["scenario.N=3"], "the plan sets scenario.N per cell"),
        (["scenario.channels=[0,0,0,0,0]"], "the plan sets scenario.channels per cell"),
        (["curve=oval"], "plan.families"),
        (["-m"], "runs its own sweeps"),
        (["plan.caps=[0],[1]"], "plan.requirements"),
        (["resume=/tmp"], "continues its own jobs"),
        (["plan.requirements=[40]", "plan.uavs=[2]"], "no ground point reaches the SNR threshold"),
        (["plan.rho=[0.5]"], "plan.rho"),
        (["plan.assignments=all"], "plan.assignments=all enumerates"),
        (["plan.uavs=[2,31]"], "plan.uavs=31 is out of range: allowed an integer >= 1 and <= 30"),
        (
            ["plan.families_up_to=2", "plan.uavs=[2,3]", "plan.families=[oval]"],
            "plan.families_up_to=2: cells of N = 3 .. 3 are answered by formations alone (plan.families has no "
            "rings), which need plan.channels=[0]",
        ),
        (["plan.families_up_to=31"], "plan.families_up_to=31 is out of range"),
    ],
)
def test_bad_plans_are_refused_with_one_line_writing_nothing(tmp_path, capsys, args, needle):
    from uavrl.plan.__main__ import main

    out = tmp_path / "plan"
    code = main([f"plan.dir={out}", *args])  # in process: the same main the command runs
    refused((code, capsys.readouterr().err), "plan", needle)
    assert not out.exists()


def test_validate_only_checks_every_job_and_writes_nothing(tmp_path, capsys):
    from uavrl.plan.__main__ import main

    out = tmp_path / "plan"
    assert main([f"plan.dir={out}", *TINY, "--validate-only"]) == 0
    assert "4 cell job(s) valid" in capsys.readouterr().err
    assert not out.exists()


def test_the_plan_is_checked_as_a_whole_against_limits_hours(tmp_path, capsys, monkeypatch):
    from uavrl.shell import resources
    from uavrl.plan.__main__ import main

    monkeypatch.setenv(resources.CALIBRATION_ENV, "0.01")  # 10 ms per evaluation: every job's cost is known
    out = tmp_path / "plan"
    with resources.time_ledger() as ledger:
        assert main([f"plan.dir={out}", *TINY, "--validate-only"]) == 0
    # 4 jobs (2 families x 2 channel counts), each a 5^3 front (tau searched) and up to 125 designs validated
    assert ledger.evaluations == 4 * (125 + 125)
    # their coverage pairs (grid points x 3 UAVs x samples of the 1000 s horizon) at the optimistic rate
    pairs = 125 * (resources.grid_points(11) * 3 * 200 + resources.grid_points(21) * 3 * 500)
    assert ledger.pair_seconds == pytest.approx(4 * pairs / resources.PAIR_TESTS_PER_S, rel=1e-12)
    total = ledger.pair_seconds + ledger.evaluations * 0.01
    assert 10.0 < total < 10.1  # the coverage pairs at the optimistic rate add a few ms
    # the lower bound printed counts only the work certain to be made: the 4 x 125 searched designs, not the
    # validation's bound (a front may hold a single design)
    assert ledger.sure_evaluations == 4 * 125
    search_pairs = 125 * resources.grid_points(11) * 3 * 200
    assert ledger.sure_pair_seconds == pytest.approx(4 * search_pairs / resources.PAIR_TESTS_PER_S, rel=1e-12)
    sure = ledger.sure_pair_seconds + ledger.sure_evaluations * 0.01
    assert 5.0 < sure < 5.01
    assert f"at least {resources.duration(sure)} of computing together" in capsys.readouterr().err
    # the estimate times what a front is expected to validate, not the bound: 125 searched, 16 validated
    from uavrl.plan.cell import EXPECTED_FRONT

    counts = sorted({n for n, _ in ledger.work})
    assert counts == [EXPECTED_FRONT, 125] and sum(n for n, _ in ledger.work) == 4 * (125 + EXPECTED_FRONT)
    # each job alone fits 5 s (2.5 s), all four do not (10 s): refused before anything runs
    code = main([f"plan.dir={out}", *TINY, "limits.hours=0.0014"])
    refused(
        (code, capsys.readouterr().err),
        "plan",
        "the plan's cell jobs (up to 1,000 evaluations) "
        f"take at least {total / 3600:.3g} h on this machine together at that size but limits.hours allows 0.0014 h",
    )
    assert not out.exists()


def test_a_folder_that_is_not_a_plans_is_refused(tmp_path):
    out = tmp_path / "plan"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    refused(plan(f"plan.dir={out}", *TINY, cwd=tmp_path), "plan", "plan.dir")


@pytest.mark.parametrize(
    "where",
    [
        "",
        "cells",
        "cells/oval_tau",
        "cells/oval_tau/N3_K0_snr0.1_rho4000.0_H100.0",
        "cells/oval_tau/N3_K0_snr0.1_rho4000.0_H100.0/cell.json",
    ],
)
def test_a_link_in_a_plans_folder_is_refused_writing_nothing(tmp_path, capsys, where):
    """plan.dir, or any folder or file under it (a finished cell's folder replaced by a link), given
    as a symbolic link is refused with one line naming it, as every run folder is: the planner
    neither writes through it (plan.dir: cells, multirun.yaml, PLAN.md) nor reads a cell through it."""
    from uavrl.plan.__main__ import main

    out, victim = tmp_path / "plan", tmp_path / "victim"
    victim.mkdir()
    link = out / where if where else out
    link.parent.mkdir(parents=True, exist_ok=True)
    if where.endswith(".json"):
        (victim / "cell.json").write_text("{}")
        os.symlink(victim / "cell.json", link)
    else:
        os.symlink(victim, link)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    code = main([f"plan.dir={out}", *TINY])
    shown = f"plan.dir={str(out)!r} is a symbolic link" if not where else f"{where} is a symbolic link"
    refused((code, capsys.readouterr().err), "plan", shown)
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


# ---- a tiny plan end to end --------------------------------------------------------------------------
def cells_of(out: Path) -> dict[str, dict]:
    return {str(f.parent.relative_to(out)): json.loads(f.read_text()) for f in out.glob("cells/*/*/cell.json")}


def test_a_tiny_plan_end_to_end_resumes_only_missing_cells(tmp_path):
    out = tmp_path / "plan"
    p = plan(f"plan.dir={out}", *TINY, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    # nested bars (the plan's cells, each cell's front) piped: plain lines, no cursor movement
    assert "\x1b[" not in p.stderr and "\r" not in p.stderr, repr(p.stderr[-2000:])
    cells = cells_of(out)
    assert len(cells) == 4  # (spiral, oval) x (own channels, full reuse) for N = 3
    report = json.loads((out / "plan.json").read_text())
    assert [c["N"] for c in report["cells"]] == [3, 3] and report["missing_cells"] == 0
    for c in report["cells"]:
        # 3 disks of R = 3124 m (0.781 rho) cannot cover the cell (r_3 = 0.866 rho): certified for T_max = 0
        assert c["covering"] == "impossible"
        assert c["answers"]["0.0"]["status"] == "certified_infeasible"
        # the answer for 100 s is the least validated power within 100 s over both families' cells,
        # a design within the flight limits first
        mine = [
            (r["flight"]["within_limits"] is False, r["avg_power_w"], k)
            for k, v in cells.items()
            if v["cell"]["channels"] == c["channels"]
            for r in v["validated"]
            if r["avg_power_w"] is not None and r["tmax_worst_s"] <= 100.0
        ]
        a = c["answers"]["100.0"]
        if mine:
            assert a["status"] == "found" and a["avg_power_w"] == min(mine)[1]
            assert a["family"] == min(mine)[2].split("/")[1]
        else:
            assert a["status"] == "not_found"
    # every validated design carries its flight envelope; an answer outside the limits is marked
    assert all(isinstance(r["flight"]["within_limits"], bool) for v in cells.values() for r in v["validated"])
    flagged = [
        a
        for c in report["cells"]
        for a in c["answers"].values()
        if a["status"] == "found" and a["within_flight_limits"] is False
    ]
    for v in cells.values():  # the scenario in force, as cell.json states it (0.1 dB, Table 1)
        assert v["scenario"]["gamma_eff_db"] == pytest.approx(0.1, abs=1e-12)
        assert v["scenario"]["coverage_radius_m"] == pytest.approx(math.sqrt(1e7 / 10**0.01 - 1e4), rel=1e-12)
        assert v["floor_w"] == pytest.approx(FLOOR, rel=1e-12)
    md = (out / "PLAN.md").read_text()
    for c in report["cells"]:  # every found answer's power is in its table, as PLAN.md prints it
        a = c["answers"]["100.0"]
        if a["status"] == "found":
            assert f"| {a['avg_power_w']:.2f}" in md
    assert "## The fewest UAVs" in md and "✗ certified" in md and "(N ≤ 3 certified impossible)" in md
    # full coverage by formations, beside the families' answers: at 0.1 dB exactly four (docs/planning.md)
    (row,) = report["formations"]
    assert (row["lower"], row["found"], row["exact"]) == (4, 4, True) and row["within_flight_limits"]
    assert f"| 0.1 dB | 4000 | 100 | 4 | 4 | yes | {row['avg_power_w']:.2f} |" in md
    off = [f for f in report["fewest_uavs"] if f["within_flight_limits"] is False]
    assert md.count("†") == len(flagged) + len(off) + 1  # one per flagged answer and fewest, and the legend
    # the fewest-UAV answers' designs are printed as commands that evaluate them when pasted back
    own = next(c for c in report["cells"] if c["channels"] == 0)["answers"]["100.0"]
    if own["status"] == "found":
        import shlex

        assert f"  {own['command']}\n" in md
        ev = subprocess.run(
            [sys.executable, *shlex.split(own["command"])[1:], f"hydra.run.dir={tmp_path / 'ev'}"],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert ev.returncode == 0, ev.stderr[-2000:]
        got = json.loads(ev.stdout.strip().splitlines()[-1])
        assert got["avg_power_w"] == pytest.approx(own["avg_power_w"], rel=1e-12)
        assert got["tmax_worst_s"] == own["tmax_worst_s"]
    png = out / "plan_rho4000_H100.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # one cell lost: the same command computes that one only, and the answers are the same
    lost = next(out.glob("cells/oval_tau/N3_K1*"))
    shutil.rmtree(lost)
    stamps = {f: f.stat().st_mtime_ns for f in out.glob("cells/*/*/cell.json")}
    time.sleep(0.01)
    p = plan(f"plan.dir={out}", *TINY, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stderr.count("nothing to do") == 3
    assert all(f.stat().st_mtime_ns == t for f, t in stamps.items())
    assert json.loads((out / "plan.json").read_text())["cells"] == report["cells"]

    # the caps choose what is reported, not what a cell computes: new caps reuse every cell
    caps = [a for a in TINY if not a.startswith("plan.caps=")] + ["plan.caps=[0,50,1000]"]
    p = plan(f"plan.dir={out}", *caps, cwd=tmp_path)
    assert p.returncode == 0 and p.stderr.count("nothing to do") == 4, p.stderr[-3000:]
    assert set(json.loads((out / "plan.json").read_text())["cells"][0]["answers"]) == {"0.0", "50.0", "1000.0"}
    # a preset whose plan.* changed (its lists, as after an upgrade) still reuses every cell: plan.* is
    # recorded in each cell's config but never changes what the cell computes
    edited = 0
    for f in out.glob("cells/*/*/config.yaml"):
        text = re.sub(r"(?m)^(  families_up_to:) .*$", r"\1 29", f.read_text())
        edited += text != f.read_text()
        f.write_text(text)
    assert edited == 4
    stamps = {f: f.stat().st_mtime_ns for f in out.glob("cells/*/*/cell.json")}
    p = plan(f"plan.dir={out}", *caps, cwd=tmp_path)
    assert p.returncode == 0 and p.stderr.count("nothing to do") == 4, p.stderr[-3000:]
    assert all(f.stat().st_mtime_ns == t for f, t in stamps.items())

    # other physics in the same folder is refused before anything runs
    refused(plan(f"plan.dir={out}", *TINY, "scenario.gamma0_db=71", cwd=tmp_path), "plan", "another experiment")
    # a planted impossible number in a cell is refused, naming its folder
    f = next(f for f in out.glob("cells/*/N3_K0*/cell.json") if json.loads(f.read_text())["validated"])
    obj = json.loads(f.read_text())
    obj["validated"][0]["avg_power_w"] = 50.0
    f.write_text(json.dumps(obj))
    refused(plan(f"plan.dir={out}", *TINY, cwd=tmp_path), "plan", "below the level-flight floor")


@pytest.mark.slow
def test_the_quick_preset_within_five_minutes(tmp_path):
    t0 = time.monotonic()
    p = plan("plan=quick", f"plan.dir={tmp_path / 'quick'}", cwd=tmp_path, timeout=900)
    took = time.monotonic() - t0
    assert p.returncode == 0, p.stderr[-3000:]
    assert took < 300, took
    report = json.loads((tmp_path / "quick" / "plan.json").read_text())
    assert report["missing_cells"] == 0 and len(report["cells"]) == 5 * 2 * 2
    statuses = {a["status"] for c in report["cells"] for a in c["answers"].values()}
    assert "found" in statuses and "certified_infeasible" in statuses
    for c in report["cells"]:
        for a in c["answers"].values():
            if a["status"] == "found":
                assert a["avg_power_w"] >= c["floor_w"]


# ---- channel assignments as a design variable ---------------------------------------------------------
STIRLING = {(4, 2): 7, (5, 1): 1, (5, 2): 15, (5, 3): 25, (5, 4): 10, (5, 5): 1, (6, 3): 90, (7, 4): 350}


@pytest.mark.parametrize("n, k", sorted(STIRLING))
def test_partitions_are_every_partition_once(n, k):
    from uavrl.physics.interference import partitions

    got = partitions(n, k)
    assert len(got) == STIRLING[(n, k)]  # Stirling numbers of the second kind
    blocks = {frozenset(frozenset(i for i, c in enumerate(a) if c == label) for label in set(a)) for a in got}
    assert len(blocks) == len(got)  # no two strings are the same partition
    for a in got:
        assert len(a) == n and len(set(a)) == k
        CellSettings(N=n, channels=k, assignment=a)  # each is a valid cell


@pytest.mark.parametrize("assignment, k", [("0101", 2), ("10", 2), ("0120", 2), ("0011", 3), ("00a", 2)])
def test_a_bad_assignment_is_refused(assignment, k):
    n = len(assignment) if assignment != "0101" else 3
    with pytest.raises(ConfigError, match="cell.assignment"):
        CellSettings(N=n, channels=k, assignment=assignment)


def test_with_every_assignment_the_cheapest_partition_answers_and_is_named():
    from uavrl.plan.assemble import key_of, plan_report
    from uavrl.plan.settings import PlanSettings

    s = PlanSettings(
        uavs=(3,),
        requirements=(0.1,),
        channels=(2,),
        caps=(50.0,),
        families=("oval",),
        assignments="all",
        search_tau=False,
    )
    base = CellSettings(N=3, channels=2)
    powers = {"001": 130.0, "010": 120.0, "011": 125.0}
    found = {}
    for a, p in powers.items():
        c = cell([row(40.0, p)], n=3)
        c["cell"].update(channels=2, assignment=a)
        c["scenario"] = {"channels": [int(x) for x in a]}
        found[("oval", key_of(base, a))] = c
    report = plan_report(s, found)
    got = report["cells"][0]["answers"]["50.0"]
    assert got["status"] == "found" and got["avg_power_w"] == 120.0
    assert got["family"] == "oval 010" and got["channel_labels"] == [0, 1, 0]
    del found[("oval", key_of(base, "011"))]
    assert plan_report(s, found)["cells"][0]["answers"]["50.0"]["status"] == "missing"
    assert plan_report(s, found)["missing_cells"] == 1


def test_channels_by_proximity_are_one_assignment_per_cell_and_static_where_only_one_partition_exists():
    from uavrl.plan.__main__ import phases
    from uavrl.plan.assemble import assignments_of
    from uavrl.plan.settings import PlanSettings

    s = PlanSettings(
        uavs=(2, 3, 5),
        requirements=(0.1,),
        channels=(0, 1, 2),
        caps=(50.0,),
        families=("oval",),
        assignments="proximity",
        search_tau=False,
    )
    assert assignments_of(CellSettings(N=5, channels=2), s) == ["proximity"]
    assert assignments_of(CellSettings(N=5, channels=0), s) == [""]
    moving = CellSettings(N=5, channels=2, assignment="proximity").scenario_values()
    assert moving["assignment"] == "proximity" and moving["channels"] == [0, 1, 0, 1, 0]
    Scenario(**moving)  # a valid scenario
    for n, k in ((2, 2), (5, 1), (3, 3)):  # one partition: the static case
        v = CellSettings(N=n, channels=k, assignment="proximity").scenario_values()
        assert v["assignment"] == "static" and v == CellSettings(N=n, channels=k).scenario_values() | {
            "assignment": "static"
        }
    jobs = {p.name: p.overrides for p in phases(s, [])}
    assert "cell.assignment=proximity" in jobs["oval K=2"] and "cell.assignment=proximity" in jobs["oval K=1"]
    assert not any(a.startswith("cell.assignment") for a in jobs["oval K=0"])


def test_an_unknown_family_is_refused_naming_only_the_families_a_plan_takes():
    """Guards plan.families checked against every registered family: its message offered fourier,
    which the next check refuses (its parameters are built per fleet)."""
    from uavrl.physics import CURVES
    from uavrl.plan.settings import PlanSettings

    plannable = [*(f for f, c in CURVES.items() if c.own_names), "rings"]
    assert "fourier" in CURVES and "fourier" not in plannable
    with pytest.raises(
        ConfigError, match=rf"^plan.families='circle' is not a known option: allowed {', '.join(plannable)}$"
    ):
        PlanSettings(families=("circle",))
    with pytest.raises(
        ConfigError, match=rf"curve=fourier builds its parameters per fleet .* allowed {', '.join(plannable)}$"
    ):
        PlanSettings(families=("fourier",))


def test_validating_every_assignment_composes_the_shared_config_once(tmp_path, capsys, monkeypatch):
    """Guards a full Hydra compose per sweep job while validating (about a second each: the documented
    plan.assignments=all example has 408 jobs): the jobs of one (family, K, N) differ only in
    cell.assignment, a plain value, so their shared config is composed once."""
    import hydra

    from uavrl.plan.__main__ import main

    calls = []
    real = hydra.compose
    monkeypatch.setattr(hydra, "compose", lambda *a, **k: calls.append(1) or real(*a, **k))
    out = tmp_path / "plan"
    args = [
        f"plan.dir={out}",
        *TINY,
        "plan.uavs=[4]",
        "plan.channels=[2]",
        "plan.families=[oval]",
        "plan.assignments=all",
        "--validate-only",
    ]
    assert main(args) == 0
    assert "7 cell job(s) valid" in capsys.readouterr().err  # S(4, 2) = 7 partitions
    assert len(calls) <= 3, len(calls)  # the plan's own, the sweep's base, the jobs' shared config
    assert not out.exists()


def test_formation_rows_answer_every_snr_requirement_on_own_channels():
    """One row per (requirement, rho, H) of an SNR plan with own channels, each fewest_uavs' answer for
    that cell (3 dB: exactly six; 10 dB: at least 17, 25 found); none for a rate plan or a plan
    without own channels (the certificate needs orthogonal channels and a fixed threshold)."""
    from uavrl.physics import FlightSpec, Scenario
    from uavrl.plan.report import formation_rows, formation_table
    from uavrl.plan.settings import PlanSettings

    s = PlanSettings(requirements=(3.0, 10.0), channels=(0, 1), rho=(4000.0,), H=(100.0,))
    rows = formation_rows(s, Scenario(), FlightSpec())
    assert [(r["requirement"], r["lower"], r["found"], r["exact"]) for r in rows] == [
        (3.0, 6, 6, True),
        (10.0, 17, 25, False),
    ]
    text = "\n".join(formation_table({"formations": rows, "unit": "dB"}))
    assert "| 3 dB | 4000 | 100 | 6 | 6 | yes | 103.79 |" in text and "| 10 dB | 4000 | 100 | 17 | 25 | no |" in text
    assert formation_rows(PlanSettings(requirement="rate", requirements=(0.2,)), Scenario(), FlightSpec()) == []
    assert formation_rows(PlanSettings(channels=(1,)), Scenario(), FlightSpec()) == []


# ---- certified formations among the answers -----------------------------------------------------------
def formation_plan(**kw):
    """A plan of own-channel SNR cells and its :func:`cell_physics` (the formations of Table 1's cell)."""
    from uavrl.physics import FlightSpec
    from uavrl.plan.assemble import cell_physics
    from uavrl.plan.settings import PlanSettings

    s = PlanSettings(**{"channels": (0,), "families": ("oval",), "search_tau": False, **kw})
    return s, cell_physics(s, Scenario(), FlightSpec())


def test_a_formation_cheaper_than_the_families_answers_at_every_cap_and_the_fewest_table_picks_it():
    """0.1 dB, N = 3, 4: four UAVs on the widest covering ring circled at 99.90 W (T_max = 0 certified over the continuum)
    beats the oval's 100.08 W at T_max = 0 and 10 s and answers both caps, marked F certified with its
    slack; at 100 s an oval design 0.01 W cheaper wins (the least over both, not the formation always).
    A tie goes to the certified formation. N = 3 has none (three disks cannot cover: r_3 = 0.866 rho >
    R = 0.781 rho) and is certified infeasible at T_max = 0, so the fewest there is 4, exact (the proven
    lower bound 4 met by a certified fleet); at 10 s the oval's 3 UAVs are the fewest, not exact."""
    from uavrl.plan.assemble import FORMATION, key_of, plan_report
    from uavrl.plan.report import fewest_table, markdown, power_tables

    s, physics = formation_plan(uavs=(3, 4), requirements=(0.1,), caps=(0.0, 10.0, 100.0))
    f = physics[key_of(CellSettings(N=4, channels=0))]["formation"]
    assert f["certified"] and f["tmax_worst_s"] == 0.0 and f["within_flight_limits"]
    assert f["avg_power_w"] == pytest.approx(99.9045, abs=5e-5)
    assert physics[key_of(CellSettings(N=3, channels=0))]["formation"] is None
    cheaper = f["avg_power_w"] - 0.01
    found = {
        ("oval", key_of(CellSettings(N=4, channels=0))): cell([row(0.0, 100.08), row(50.0, cheaper)], n=4),
        ("oval", key_of(CellSettings(N=3, channels=0))): cell([row(5.0, 993.0)], impossible=True, n=3),
    }
    report = plan_report(s, found, physics)
    four = next(c for c in report["cells"] if c["N"] == 4)
    for cap in ("0.0", "10.0"):
        assert four["answers"][cap] is f and four["answers"][cap]["family"] == FORMATION
    assert four["answers"]["100.0"]["family"] == "oval" and four["answers"]["100.0"]["avg_power_w"] == cheaper
    # a tie: the certified formation answers; a family a hair cheaper: the family does
    tie = cell([row(0.0, f["avg_power_w"])], n=4)
    assert (
        plan_report(s, {**found, ("oval", key_of(CellSettings(N=4, channels=0))): tie}, physics)["cells"][1]["answers"][
            "0.0"
        ]["family"]
        == FORMATION
    )
    hair = cell([row(0.0, f["avg_power_w"] - 1e-9)], n=4)
    assert (
        plan_report(s, {**found, ("oval", key_of(CellSettings(N=4, channels=0))): hair}, physics)["cells"][1][
            "answers"
        ]["0.0"]["family"]
        == "oval"
    )
    three = next(c for c in report["cells"] if c["N"] == 3)
    assert three["answers"]["0.0"]["status"] == "certified_infeasible"
    fewest = {r["cap_s"]: r for r in report["fewest_uavs"]}
    assert (fewest[0.0]["fewest"], fewest[0.0]["lower_bound"], fewest[0.0]["exact"]) == (4, 4, True)
    assert (fewest[10.0]["fewest"], fewest[10.0]["exact"]) == (3, False)
    table = "\n".join(fewest_table(report))
    assert "| 0.1 dB | own | 4000 | 100 | 4 exact (N ≤ 3 certified impossible) | 3 | 3 |" in table
    slack = f"{math.floor(f['certificate']['slack_m'] * 1000) / 1000:.3f}"
    powers = "\n".join(power_tables(report))
    assert f"| {f['avg_power_w']:.2f} (F certified, slack {slack} m) |" in powers
    md = markdown(report, [], [])
    assert "F = the cell's certified formation" in md and f["command"] in md


def test_exact_only_where_the_proven_lower_bound_is_met_by_a_certified_fleet():
    """5 dB: R = 0.444 rho, the area bound leaves N = 8 open, the shipped 8-cover does not certify and
    the 9-cover does (inner circles): with the families off (plan.families_up_to=0) the fewest is 9,
    not exact (lower 8). A found answer at the lower bound that is not certified (a grid's T_max = 0)
    is not exact either."""
    from uavrl.plan.assemble import plan_report

    s, physics = formation_plan(uavs=(8, 9), requirements=(5.0,), caps=(0.0, 30.0), families_up_to=0)
    report = plan_report(s, {}, physics)
    assert report["missing_cells"] == 0 and all(c["fronts"] == {} for c in report["cells"])
    eight, nine = report["cells"]
    assert eight["answers"]["0.0"]["status"] == "not_found" and eight["covering"] == "unknown"
    assert nine["answers"]["0.0"]["certified"] and nine["answers"]["30.0"]["certified"]
    (zero, thirty) = report["fewest_uavs"]
    assert (zero["fewest"], zero["lower_bound"], zero["exact"]) == (9, 8, False)
    assert thirty["fewest"] == 9 and thirty["exact"] is False
    rows = [{"N": 4, "answer": {"status": "found"}, "certified": False}]
    assert fewest_uavs(rows, (4,), 4)["exact"] is False
    rows[0]["certified"] = True
    assert fewest_uavs(rows, (4,), 4)["exact"] is True and fewest_uavs(rows, (4,), 3)["exact"] is False


def test_the_printed_fewest_design_pasted_back_certifies_with_the_printed_slack(tmp_path):
    """5 dB, N = 9 (formations alone): PLAN.md's command for the fewest fleet, pasted as printed and run
    at a small grid, certifies the cover with at least the printed slack (the certificate's, rounded
    down to the mm) and gives the answer's power and T_max = 0. Its inner circles spend the slack down
    to formations.KNIFE_EDGE margins: a knife edge of one margin would fail here by rounding."""
    import re
    import shlex

    from uavrl.physics.certificate import CERT_MARGIN_M
    from uavrl.physics.formations import KNIFE_EDGE
    from uavrl.plan.assemble import plan_report
    from uavrl.plan.report import markdown

    s, physics = formation_plan(uavs=(9,), requirements=(5.0,), caps=(0.0,), families_up_to=0)
    report = plan_report(s, {}, physics)
    md = markdown(report, [], [])
    (cmd,) = re.findall(r"^  (python -m uavrl\.evaluate .*)$", md, re.M)
    (printed,) = re.findall(r"certified formation \([^,]+, slack ([0-9.]+) m", md)
    a = report["cells"][0]["answers"]["0.0"]
    assert a["certificate"]["slack_m"] == pytest.approx(KNIFE_EDGE * CERT_MARGIN_M, abs=1e-9)
    args = shlex.split(cmd)
    p = subprocess.run(
        [sys.executable, *args[1:], "coverage.grid_n=21", "coverage.dt=1", f"hydra.run.dir={tmp_path / 'r'}"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["cover_certificate"]["status"] == "certified_feasible"
    assert got["cover_certificate"]["slack_m"] >= float(printed) and float(printed) == 0.002  # 2.5 mm, rounded down
    assert got["cover_certificate"]["slack_m"] == pytest.approx(a["certificate"]["slack_m"], abs=1e-9)
    assert got["avg_power_w"] == pytest.approx(a["avg_power_w"], rel=1e-9) and got["tmax_worst_s"] == 0.0


def test_the_largest_plan_is_the_shipped_covers_largest_fleet():
    """plan.uavs is bounded by uavrl/data/covers.json (every fleet has its formation): MAX_UAVS is its
    largest N, and every N up to it is in the file."""
    from importlib import resources

    from uavrl.plan.settings import MAX_UAVS

    covers = json.loads(resources.files("uavrl.data").joinpath("covers.json").read_text())["covers"]
    assert set(map(int, covers)) == set(range(1, MAX_UAVS + 1))


# ---- every formation answer validated at the report resolution -----------------------------------------
REPORT = ("coverage.grid_n=21", "coverage.dt=2")
"""A small report resolution (the search one of :data:`TINY` is env.grid_n=11, env.dt=5)."""


def evaluated(command: str, cwd: Path) -> dict:
    """``command`` (a ``python -m uavrl.evaluate`` line) pasted into a shell: its JSON line."""
    import shlex

    p = subprocess.run(
        [sys.executable, *shlex.split(command)[1:], f"hydra.run.dir={cwd / 'ev'}"],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_a_formation_answer_carries_its_validation_equal_to_its_printed_command_evaluated(tmp_path):
    """0.1 dB, N = 4: the formation answer holds, beside its certificate, what its printed design read
    at the report resolution (grid 21, dt 2 s: worst T_max 0 s, P_c 1 at all 317 points, 4 UAVs) and
    exactly what ``python -m uavrl.evaluate`` gives for its command; the maps' power equals the closed
    form (eq. 16 on circles) to rounding (a steady circle's eq. 8 is the same at every instant)."""
    from uavrl.physics import FlightSpec
    from uavrl.plan.assemble import cell_physics, key_of

    s, _ = formation_plan(uavs=(4,), requirements=(0.1,), caps=(0.0,))
    f = cell_physics(s, Scenario(), FlightSpec(), REPORT)[key_of(CellSettings(N=4, channels=0))]["formation"]
    v = f["validated"]
    assert f["certificate"]["slack_m"] > 0 and f["tmax_worst_s"] == 0.0
    assert (v["grid_n"], v["dt_s"], v["uavs"], v["tmax_worst_s"], v["pc_min"]) == (21, 2.0, 4, 0.0, 1.0)
    assert v["avg_power_w"] == pytest.approx(f["avg_power_w"], rel=1e-12)
    got = evaluated(f["command"], tmp_path)
    assert (got["avg_power_w"], got["tmax_worst_s"], got["coverage_min"], got["grid_points"]) == (
        v["avg_power_w"],
        v["tmax_worst_s"],
        v["pc_min"],
        v["grid_points"],
    )
    assert (got["conventions"]["grid_n"], got["conventions"]["coverage_dt_s"]) == (v["grid_n"], v["dt_s"])
    assert got["covering_bound"]["uavs"] == v["uavs"]


def _slipped(monkeypatch, slip):
    """formations.formation_of with ``slip`` applied to what it returns (the certificate kept)."""
    from uavrl.physics import formations

    real = formations.formation_of
    monkeypatch.setattr(formations, "formation_of", lambda *a, **k: slip(real(*a, **k)))


@pytest.mark.parametrize(
    "slip, needle",
    [
        (
            lambda f: dataclasses.replace(f, centres=f.centres[:-1], harmonic=f.harmonic[:-1]),
            "flies 3 UAV(s), the cell has 4",
        ),
        (lambda f: dataclasses.replace(f, centres=0.2 * f.centres), "reads worst T_max"),
        (lambda f: dataclasses.replace(f, power_w=f.power_w * (1 + 1e-6)), "its closed form (eq. 16 on circles)"),
    ],
)
def test_a_formation_whose_design_contradicts_its_certificate_is_an_internal_error_naming_the_cell(
    monkeypatch, slip, needle
):
    """A slip between a certified formation and the design it prints (a UAV skipped, the circles
    shrunk, a power other than its design's) is never reported: the validation raises, naming the cell."""
    from uavrl.physics import FlightSpec
    from uavrl.plan.assemble import cell_physics
    from uavrl.plan.cell import FormationError

    s, _ = formation_plan(uavs=(4,), requirements=(0.1,), caps=(0.0,))
    _slipped(monkeypatch, slip)
    with pytest.raises(FormationError, match=r"internal error: cell N=4, 0\.1 dB, own channels.*" + re.escape(needle)):
        cell_physics(s, Scenario(), FlightSpec(), REPORT)


def test_a_plan_validates_its_formations_at_the_report_resolution_once_and_says_so(tmp_path, monkeypatch):
    """A formations-only plan (N = 4, 0.1 dB) searched at grid 11, dt 5 s and reported at grid 21,
    dt 2 s: the answer's validation is the report resolution's (a slip to the search resolution reads
    another grid), PLAN.md's formation rows say so, a second run reads the kept validation back
    (evaluating nothing), and a planted slip in the formation stops the plan (exit 1, one line naming
    the cell) writing no PLAN.md."""
    out = tmp_path / "plan"
    args = (
        f"plan.dir={out}",
        "plan.uavs=[4]",
        "plan.requirements=[0.1]",
        "plan.channels=[0]",
        "plan.families_up_to=0",
        "plan.caps=[0,10]",
        "env.grid_n=11",
        "env.dt=5",
        *REPORT,
    )
    p = plan(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    report = json.loads((out / "plan.json").read_text())
    a = report["cells"][0]["answers"]["0.0"]
    v = a["validated"]
    assert a["family"] == "certified_formation" and (v["grid_n"], v["dt_s"], v["tmax_worst_s"]) == (21, 2.0, 0.0)
    assert report["formations"][0]["validated"] == v
    assert v["grid_points"] == 317  # grid 21's (the evaluate of the test above); grid 11 holds fewer
    md = (out / "PLAN.md").read_text()
    assert md.count("validated: worst T_max 0 s at grid 21, dt 2 s") == 1  # the fewest-UAV design's line
    assert "| rigid rotation | worst T_max 0 s at grid 21, dt 2 s |" in md
    assert "evaluated at the report resolution (grid 21, dt 2 s), reads worst T_max 0 s, least P_c 1" in md
    (kept,) = (out / "cells" / "certified_formation").glob("N4_*.json")
    stamp = kept.stat().st_mtime_ns
    p = plan(*args, cwd=tmp_path)
    assert p.returncode == 0 and kept.stat().st_mtime_ns == stamp, p.stderr[-3000:]
    assert json.loads((out / "plan.json").read_text())["cells"] == report["cells"]
    (out / "PLAN.md").unlink()
    broken = tmp_path / "broken"  # formation_of flying three of the four UAVs, in the planner's own process
    broken.mkdir()
    (broken / "sitecustomize.py").write_text(
        "import dataclasses\nfrom uavrl.physics import formations\nreal = formations.formation_of\n"
        "formations.formation_of = lambda *a, **k: (lambda f: f and dataclasses.replace(f, centres=f.centres[:-1], "
        "harmonic=f.harmonic[:-1]))(real(*a, **k))\n"
    )
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(broken), str(ROOT)]))
    p = plan(*args, cwd=tmp_path)
    assert p.returncode == 1 and not (out / "PLAN.md").exists(), p.stderr[-3000:]
    assert "uavrl.plan: internal error: cell N=4, 0.1 dB, own channels" in p.stderr and "flies 3 UAV(s)" in p.stderr


def test_a_finished_cell_computed_again_counts_once_in_the_plans_bar(tmp_path, monkeypatch):
    """A finished cell that runs again (here: a key a resume may change, pareto.batch, edited in its
    recorded config) was counted by the plan's bar at the start and again when it finished, so the bar
    ran past its total ("134/?" over 128 cells); it counts once."""
    from contextlib import contextmanager

    import uavrl.core.progress as progress
    from uavrl.plan.__main__ import main

    one = [a for a in TINY if not a.startswith(("plan.families=", "plan.channels="))]
    one += ["plan.families=[oval]", "plan.channels=[0]"]
    out = tmp_path / "p"
    monkeypatch.chdir(tmp_path)
    assert main([f"plan.dir={out}", *one]) == 0
    (cfg,) = out.glob("cells/*/*/config.yaml")
    edited = re.sub(r"(?m)^(  batch:) 64$", r"\1 7", cfg.read_text())
    assert edited != cfg.read_text()
    cfg.write_text(edited)
    bars, real = [], progress.progress_bar

    @contextmanager
    def recording(*a, **k):
        with real(*a, **k) as bar:
            if k.get("desc") == "plan cells":
                update, bar.most = bar.update, bar.n

                def counted(n: int = 1) -> None:
                    update(n)
                    bar.most = max(bar.most, bar.n)

                bar.update = counted
                bars.append(bar)
            yield bar

    monkeypatch.setattr(progress, "progress_bar", recording)
    assert main([f"plan.dir={out}", *one]) == 0
    (bar,) = bars
    assert bar.total == 1 and bar.most <= 1
