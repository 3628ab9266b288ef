"""The quick amortised judgement, end to end as a user runs it: a policy and its context-blind ablation
trained on the default distribution, then judged on held-out contexts against per-query CMA-ES."""

import json
import math

import pytest

FAST = ["train=amortize_quick", "env.grid_n=21", "env.dt=2", "coverage.grid_n=41", "coverage.dt=0.5", "validation=8"]


@pytest.mark.slow
def test_quick_judgement(tmp_path):
    from helpers import uavrl

    for name, extra in (("policy", []), ("blind", ["blind=true"])):
        p = uavrl("amortize", f"hydra.run.dir={tmp_path / name}", *FAST, *extra, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
    out = tmp_path / "judge"
    p = uavrl(
        "amortize",
        "judge",
        f"policy={tmp_path / 'policy'}",
        f"blind_policy={tmp_path / 'blind'}",
        "heldout=6",
        "budget=200",
        "refine=30",
        f"hydra.run.dir={out}",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "result.json").read_text())
    rows = [json.loads(x) for x in (out / "rows.jsonl").read_text().splitlines()]
    assert len(rows) == s["contexts"] == 6 and set(s["methods"]) == {"zero_shot", "refined", "search", "blind"}
    assert sorted(int(k) for k in s["ladder"]) == [10, 25, 50, 100, 200]
    for r in rows:
        assert r["search"]["evaluations"] == 200 and r["refined"]["evaluations"] == 30
        # the refinement keeps the zero-shot design when it finds nothing better
        z, f = r["zero_shot"], r["refined"]
        assert (f["feasible"], -f["avg_power_w"] if f["feasible"] else 0) >= (
            z["feasible"],
            -z["avg_power_w"] if z["feasible"] else 0,
        )
    assert s["methods"]["zero_shot"]["mean_seconds"] < 0.1  # one forward pass
    table = (out / "judge.md").read_text()
    assert "| policy, zero-shot |" in table and "| context-blind policy |" in table and "CMA-ES stopped at" in table
    assert (out / "gaps.png").stat().st_size > 10_000
    assert math.isfinite(s["train"]["seconds"])
