"""Amortised planning (uavrl.amortize): the context distribution, the contextual environment, a policy
trained on it, its queries and the judgement's arithmetic."""

import dataclasses
import json
import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from uavrl.amortize.context import FEATURES, ContextSettings, features, reach
from uavrl.amortize.env import ContextEnv, problem_of
from uavrl.amortize.judge import JudgeConfig, equal_quality, gaps, summarise
from uavrl.amortize.space import ContextSpace
from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import build_physics, build_problem
from uavrl.physics import evaluate_designs

QUICK = [
    "train=amortize_quick",
    "train.total_frames=512",
    "train.init_random_frames=128",
    "env.grid_n=15",
    "env.dt=5",
    "coverage.grid_n=21",
    "coverage.dt=2",
    "validation=8",
    "logger=csv",
]


def _base(overrides=()):
    cfg = compose("amortize", list(overrides))
    return build_physics(cfg), build_problem(cfg), cfg


# ---- the distribution -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kw,needle",
    [
        ({"rho": (6000.0, 2000.0)}, "context.rho=[6000.0, 2000.0] is inverted"),
        ({"N": ()}, "context.N=[]: allowed [low, high]"),
        ({"gamma_db": (1.0, 2.0, 3.0)}, "context.gamma_db=[1.0, 2.0, 3.0]: allowed [low, high]"),
        ({"N": (3.2, 3.8)}, "context.N=3.2 must be an integer"),
        ({"rho": (0.0, 10.0)}, "context.rho=0 is out of range"),
        ({"t_th": (-1.0, 5.0)}, "allowed caps in [0"),
    ],
)
def test_bad_distribution_is_refused_naming_the_field(kw, needle):
    with pytest.raises(ConfigError) as e:
        ContextSettings(**kw)
    assert needle in str(e.value)


def test_samples_lie_in_their_ranges():
    d = ContextSettings()
    x = d.sample(4000, torch.Generator().manual_seed(1))
    lo, hi = d.bounds()
    assert bool(((x >= lo) & (x <= hi)).all())
    assert torch.equal(x[:, 0], x[:, 0].round()) and set(x[:, 0].long().tolist()) == set(range(3, 11))
    zero = float((x[:, 4] == 0).double().mean())
    assert abs(zero - d.zero_cap_share) < 0.03  # binomial sd at n = 4000: 0.007
    assert all(d.outside(row) == [] for row in x[:50])
    assert d.outside(torch.tensor([11.0, 1.0, 3000.0, 100.0, 0.0])) == ["N=11 UAVs outside [3, 10]"]


def test_features_are_normalised_and_carry_the_geometry():
    d = ContextSettings()
    x = d.sample(256, torch.Generator().manual_seed(2))
    z = features(x, d, 70.0)
    assert z.shape == (256, len(FEATURES)) and z.dtype == torch.float32
    assert float(z.abs().max()) <= 1.0
    # R / rho from eq. (10): gamma0 / (H^2 + R^2) = gamma
    ctx = torch.tensor([5.0, 0.1, 4000.0, 100.0, 0.0], dtype=torch.float64)
    r = float(reach(ctx, 70.0)) * 4000.0
    assert 10**7.0 / (100.0**2 + r**2) == pytest.approx(10**0.01, rel=1e-12)
    fixed = ContextSettings(N=(5, 5), gamma_db=(0.1, 0.1), rho=(4000.0, 4000.0), H=(100.0, 100.0))
    zf = features(fixed.sample(8, torch.Generator().manual_seed(0)), fixed, 70.0)
    assert torch.all(zf[:, [0, 1, 2, 3, 5, 6]] == 0)  # what the distribution fixes reads 0
    pair = ContextSettings(N=(5, 5), t_th=(300.0, 300.0), zero_cap_share=0.5)
    caps = features(torch.tensor([[5.0, 1.0, 3000.0, 100.0, 0.0], [5.0, 1.0, 3000.0, 100.0, 300.0]]), pair, 70.0)
    assert caps[:, 4].tolist() == [-1.0, 1.0]  # a zero cap drawn outside t_th's range is seen apart from it


# ---- one family across contexts ---------------------------------------------------------------------
def test_lengths_scale_with_the_cell():
    phys, _, _ = _base()
    space = ContextSpace(phys, ContextSettings())
    action = torch.tensor([0.2, 0.6, -0.3])
    shapes = []
    for rho in (2000.0, 5000.0):
        p = space.physics(torch.tensor([5.0, 1.0, rho, 100.0, 0.0], dtype=torch.float64))
        assert p.scenario.rho == rho and float(p.space.box[1, 1]) == pytest.approx(rho)
        d = space.design(p, action)[0]
        shapes.append((float(d[0]) / rho, float(d[1]) / rho, float(d[2])))
        assert torch.allclose(space.action(p, d[None]), action.double(), atol=1e-12)
    assert shapes[0] == pytest.approx(shapes[1], rel=1e-12)


@pytest.mark.parametrize(
    "overrides,needle",
    [
        (["curve.per_uav=[T]"], "would change size with N"),
        (["curve=fourier", "curve.search=null"], "a policy needs one design size for every context"),
    ],
)
def test_family_whose_design_depends_on_n_is_refused(overrides, needle):
    phys, _, _ = _base(overrides)
    with pytest.raises(ConfigError) as e:
        ContextSpace(phys, ContextSettings())
    assert needle in str(e.value)


# ---- the environment --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_env():
    phys, problem, _ = _base()
    spec = dataclasses.replace(phys.coverage, grid_n=15, dt=5.0)
    return ContextEnv(ContextSpace(phys, ContextSettings()), problem, spec, 6, seed=3), spec


def test_env_specs(small_env):
    check_env_specs(small_env[0])


def test_each_rows_reward_is_its_own_scenarios_objective(small_env):
    """Every row scored again from a config of its own (scenario.*, problem.t_th): a slip that mixes the rows'
    scenarios, caps or designs changes a row's number."""
    env, spec = small_env
    td = env.rand_step(env.reset())
    nxt = td["next"]
    ctxs = td["context"]
    assert len({tuple(c.tolist()) for c in ctxs}) == ctxs.shape[0]
    for i in range(ctxs.shape[0]):
        c = ctxs[i]
        cfg = compose(
            "amortize",
            [
                f"scenario.N={int(c[0])}",
                f"scenario.gamma_db={float(c[1])!r}",
                f"scenario.rho={float(c[2])!r}",
                f"scenario.H={float(c[3])!r}",
                f"problem.t_th={float(c[4])!r}",
                f"curve.a={float(nxt['params'][i, 0])!r}",
                f"curve.b={float(nxt['params'][i, 1])!r}",
                f"curve.tau={float(nxt['params'][i, 2])!r}",
                f"curve.box.a=[0,{float(c[2])!r}]",
                f"curve.box.b=[{50 * float(c[2]) / 4000!r},{float(c[2])!r}]",
            ],
        )
        phys, problem = build_physics(cfg), build_problem(cfg)
        assert torch.equal(phys.design[0], nxt["params"][i])
        ev = evaluate_designs(phys.curve, phys.design, phys.energy, spec, "cpu", phys.flight)
        scores = problem.score(ev)
        assert float(nxt["avg_power_w"][i]) == float(scores["avg_power_w"][0])
        assert bool(nxt["feasible"][i]) == bool(scores["feasible"][0])
        paid = (
            float(scores["avg_power_w"][0])
            + problem.config.lambda_c * float(scores["violations"][0])
            + 100.0 * float(scores["flight_outside_s"][0])
        )  # eq. (22)-(23) and the flight penalty
        floor = phys.scenario.level_flight_min_power  # 99.84 W: no closed flight pays less
        assert float(nxt["reward"][i]) == pytest.approx(-math.log(paid / floor), rel=1e-6, abs=1e-7)  # float32
        assert float(phys.space.box[1, 1]) == float(c[2])  # b's box top is the row's rho
    assert bool(nxt["terminated"].all())  # one step per episode: the critic's target is the reward


def test_reward_kinds_rank_as_the_problem():
    from uavrl.amortize.env import context_reward

    _, problem, _ = _base()
    scores = {
        "objective": torch.tensor([100.0, 102.0, 120.0, 100.0]),
        "feasible": torch.tensor([True, True, True, False]),
        "avg_power_w": torch.tensor([100.0, 102.0, 120.0, 100.0]),
        "tmax_worst_s": torch.tensor([0.0, 0, 0, 9]),
        "flight_outside_s": torch.zeros(4),
        "violations": torch.tensor([0.0, 0.0, 0.0, 30.0]),
    }
    lin = context_reward(problem, scores, "problem", 99.84)
    log = context_reward(problem, scores, "log", 99.84)
    assert torch.equal(lin.argsort(), log.argsort())
    assert float(log[0] - log[1]) == pytest.approx(math.log(1.02))  # a 2 % gap reads ln 1.02 in any context
    assert float(lin[3]) == pytest.approx(-0.01 * 130.0)  # eq. (23): 30 points over the cap at 1 W each


def test_problem_of_sets_only_the_cap():
    _, problem, _ = _base()
    p = problem_of(problem, 42.0)
    assert p.config.t_th == 42.0 and p.config.lambda_c == problem.config.lambda_c and p.kind == problem.kind


def test_blind_env_sees_nothing(small_env):
    env, spec = small_env
    blind = ContextEnv(env.space, env.problem, spec, 6, seed=3, blind=True)
    td = blind.reset()
    assert torch.all(td["observation"] == 0) and not torch.all(td["context"] == 0)


# ---- the judgement's arithmetic ---------------------------------------------------------------------
def _row(powers, feasible=None, ladder=None):
    feasible = feasible or {m: True for m in powers}
    row = {
        m: {
            "avg_power_w": p,
            "feasible": feasible[m],
            "seconds": 0.5 if m == "search" else 0.001,
            "evaluations": 1000 if m == "search" else 0,
        }
        for m, p in powers.items()
    }
    row["ladder"] = {
        str(k): {"avg_power_w": p, "feasible": True, "seconds": k / 1000.0, "evaluations": k}
        for k, p in (ladder or {}).items()
    }
    return row


def test_gaps_are_relative_to_the_best_of_all_answers():
    row = _row({"zero_shot": 102.0, "search": 100.0}, ladder={10: 101.0, 1000: 100.0})
    g = gaps(row, ["zero_shot", "search"])
    assert g["zero_shot"] == pytest.approx(2.0) and g["search"] == 0.0 and g["search@10"] == pytest.approx(1.0)
    row = _row({"zero_shot": 90.0, "search": 100.0}, {"zero_shot": False, "search": True})
    assert gaps(row, ["zero_shot", "search"])["zero_shot"] == math.inf  # breaks the cap another meets
    row = _row({"zero_shot": 90.0, "search": 100.0}, {"zero_shot": False, "search": False})
    assert gaps(row, ["zero_shot", "search"])["zero_shot"] is None  # nobody meets it: not counted


def test_formation_reference_counts():
    from uavrl.amortize.judge import formation_summary

    rows = [
        _row({"zero_shot": 101.0, "search": 100.0}),
        _row({"zero_shot": 101.0, "search": 100.0}),
        _row({"zero_shot": 101.0, "search": 100.0}, {"zero_shot": False, "search": False}),
        _row({"search": 100.0}),
    ]
    for r, f in zip(rows, (99.0, 100.5, 99.9, None)):
        r["formation"] = None if f is None else {"avg_power_w": f, "within_limits": True}
    s = formation_summary(rows, ["zero_shot", "search"])
    assert s == {"contexts": 3, "cheaper": 1, "median_excess_pct": pytest.approx(100.0 / 99.0), "only_formation": 1}


def test_summary_shares_and_break_even():
    rows = [
        _row({"zero_shot": 101.0, "search": 100.0}, ladder={10: 103.0, 100: 100.5, 1000: 100.0}),
        _row({"zero_shot": 110.0, "search": 100.0}, ladder={10: 101.0, 100: 100.0, 1000: 100.0}),
        _row({"zero_shot": 90.0, "search": 95.0}, {"zero_shot": False, "search": False}, ladder={10: 96.0}),
    ]
    rows[2]["ladder"] = {str(k): {**v, "feasible": False} for k, v in rows[2]["ladder"].items()}
    s = summarise(rows, ["zero_shot", "search"], {"train_seconds": 99.0, "evaluations": 5000}, JudgeConfig())
    assert s["contexts"] == 3 and s["solvable"] == 2
    z = s["methods"]["zero_shot"]
    assert z["within_2_pct"] == 0.5 and z["within_0.2_pct"] == 0.0 and z["median_gap_pct"] == pytest.approx(5.5)
    assert s["ladder"][10]["within_2_pct"] == 0.5 and s["ladder"][100]["within_2_pct"] == 1.0
    be = s["break_even"]["zero_shot"]
    assert be["search_evaluations"] == 10  # 50 % within 2 % as CMA-ES stopped at 10
    assert be["queries_by_evaluations"] == math.ceil(5000 / 10)
    mean_s = (0.01 + 0.01 + 0.01) / 3  # the rung's mean seconds over the rows that have it
    assert be["queries_by_time"] == math.ceil(99.0 / (mean_s - 0.001))
    assert equal_quality(1.0, s["ladder"], "within_2_pct") == 100 and equal_quality(None, s["ladder"], "x") is None


# ---- the commands, as a user runs them --------------------------------------------------------------
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from helpers import uavrl

    root = tmp_path_factory.mktemp("amortized")
    p = uavrl("amortize", f"hydra.run.dir={root / 'policy'}", "context=pair", *QUICK, cwd=root)
    assert p.returncode == 0, p.stderr
    return root


def test_training_writes_a_policy(trained):
    run = trained / "policy"
    for f in ("policy.pt", "result.json", "learning_curve.png", "checkpoints/last.pt", "config.yaml"):
        assert (run / f).is_file(), f
    res = json.loads((run / "result.json").read_text())
    assert res["frames"] == 512 and res["evaluations"] == 512 + 8 * (512 // 64 // 4 + 1)


def test_policy_tells_the_two_scenarios_apart(trained):
    """Trained a few hundred frames on two contexts that differ only in the cap (0 s and 300 s): its answers
    to them differ (a policy blind to the context, or reading another row's, gives one answer)."""
    from uavrl.amortize.policy import Policy, load_policy

    pol = Policy(load_policy(str(trained / "policy")))
    a = pol.answer(torch.tensor([5.0, 0.1, 4000.0, 100.0, 0.0], dtype=torch.float64)).params
    b = pol.answer(torch.tensor([5.0, 0.1, 4000.0, 100.0, 300.0], dtype=torch.float64)).params
    assert max(abs(x - y) for x, y in zip(a, b)) > 1.0  # m or s: a different design


def test_query_answers_and_its_command_scores_it_again(trained):
    from helpers import uavrl

    from uavrl.amortize.policy import Policy, context_tensor, load_policy

    out = trained / "q"
    p = uavrl(
        "amortize",
        "query",
        f"policy={trained / 'policy'}",
        "t_th=300",
        "rho=2500",
        "extrapolate=true",
        f"hydra.run.dir={out}",
        cwd=trained,
    )  # a cell smaller than the configured box: the command carries its own
    assert p.returncode == 0, p.stderr
    res = json.loads((out / "result.json").read_text())
    z = res["zero_shot"]
    assert z["forward_ms"] < 100.0
    cmd = z["evaluate"].split()[3:]  # past "python -m uavrl.evaluate"
    assert "score it again: python -m uavrl.evaluate" in p.stdout
    cfg = compose("evaluate", cmd)
    phys = build_physics(cfg)
    ev = evaluate_designs(phys.curve, phys.design, phys.energy, phys.coverage, "cpu", phys.flight)
    pol = Policy(load_policy(str(trained / "policy")))
    rec = pol.validate(context_tensor(res["context"]), [list(z["params"].values())])[0]
    assert float(ev.avg_power_w[0]) == rec["avg_power_w"] == z["avg_power_w"]
    assert float(ev.cov.tmax_worst[0]) == z["tmax_worst_s"]


def test_query_refinement_keeps_the_better_design(trained):
    from helpers import uavrl

    out = trained / "qr"
    p = uavrl(
        "amortize", "query", f"policy={trained / 'policy'}", "t_th=0", "refine=12", f"hydra.run.dir={out}", cwd=trained
    )
    assert p.returncode == 0, p.stderr
    res = json.loads((out / "result.json").read_text())
    z, r = res["zero_shot"], res["refined"]
    assert r["evaluations"] == 12
    if z["feasible"]:  # the zero-shot design is among the refinement's candidates: never worse
        assert r["feasible"] and r["avg_power_w"] <= z["avg_power_w"]
    assert ": refined oval " in p.stdout


@pytest.mark.parametrize(
    "args,needle",
    [
        (["N=7"], "N=7 UAVs outside [5, 5]"),
        (["policy=/nonexistent"], "no policy.pt there"),
        (["gamma_db=abc"], "gamma_db"),
    ],
)
def test_query_refusals_are_one_line_and_write_nothing(trained, args, needle):
    from helpers import refused, uavrl

    out = trained / f"refused_{len(args[0])}"
    given = [a for a in args if a.startswith("policy=")] or [f"policy={trained / 'policy'}"]
    p = uavrl(
        "amortize",
        "query",
        *given,
        *[a for a in args if not a.startswith("policy=")],
        f"hydra.run.dir={out}",
        cwd=trained,
    )
    refused(p, "amortize query", needle)
    assert not out.exists()


def test_query_extrapolates_when_asked(trained):
    from helpers import uavrl

    out = trained / "extra"
    p = uavrl(
        "amortize",
        "query",
        f"policy={trained / 'policy'}",
        "N=7",
        "extrapolate=true",
        f"hydra.run.dir={out}",
        cwd=trained,
    )
    assert p.returncode == 0, p.stderr
    assert "warning: extrapolating: N=7 UAVs outside [5, 5]" in p.stderr
    assert json.loads((out / "result.json").read_text())["outside"] == ["N=7 UAVs outside [5, 5]"]


def test_a_file_that_is_no_policy_is_refused(trained):
    from helpers import uavrl

    bad = trained / "bad.pt"
    torch.save({"format": 99}, bad)
    p = uavrl("amortize", "query", f"policy={bad}", f"hydra.run.dir={trained / 'bad_q'}", cwd=trained)
    assert p.returncode == 2 and "is not a policy of format 1" in p.stderr
    p = uavrl(
        "amortize",
        "judge",
        f"policy={trained / 'policy'}",
        f"blind_policy={trained / 'policy'}",
        f"hydra.run.dir={trained / 'bad_j'}",
        cwd=trained,
    )
    assert p.returncode == 2 and "sees the context: allowed a run trained with blind=true" in p.stderr
    assert not (trained / "bad_j").exists()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["context.rho=[6000,2000]"], "context.rho=[6000.0, 2000.0] is inverted"),
        (["problem=P1"], "amortised planning poses P4"),
        (["train.total_frames=1000"], "train.total_frames=1000 is not a multiple"),
        (["curve=formation"], "is the oval's (conf/amortize.yaml): with curve=formation"),
        (["curve.per_uav=[T]"], "would change size with N"),
    ],
)
def test_training_refusals(tmp_path, args, needle):
    from helpers import uavrl

    p = uavrl("amortize", *QUICK, *args, f"hydra.run.dir={tmp_path / 'r'}", cwd=tmp_path)
    assert p.returncode == 2 and needle in p.stderr, p.stderr
    assert not (tmp_path / "r").exists()


def test_interrupted_training_resumes_to_the_same_budget(tmp_path):
    """SIGINT after a few checkpoints: exit 130, a checkpoint and no policy; resume=: every batch logged once."""

    from helpers import ENV, entry_process, interrupted

    out = tmp_path / "run"
    csv = out / "metrics/scalars/train/feasible_share.csv"
    code, err = interrupted(
        "amortize", [f"hydra.run.dir={out}", *QUICK, "train.total_frames=1280", "train.checkpoint_every=1"], csv
    )
    assert code == 130 and "Traceback" not in err, err[-2000:]
    assert (out / "checkpoints/last.pt").is_file() and not (out / "policy.pt").exists()
    p = entry_process("amortize", f"resume={out}", env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    steps = [int(float(line.split(",")[0])) for line in csv.read_text().split()]
    assert steps == list(range(64, 1280 + 1, 64))  # every batch logged once: none lost, none repeated
    res = json.loads((out / "result.json").read_text())
    assert res["frames"] == 1280 and (out / "policy.pt").is_file()


def test_the_documented_judgement_is_its_rows_summarised():
    """docs/amortized.md's held-out table is ``judge.md`` of the stored rows (tests/data/amortized_judge.json.gz:
    the default run's 100 validated rows, trimmed to what the summary reads): a slip in a share, a gap, the
    ladder or the break-even changes a printed number."""
    import gzip
    from pathlib import Path

    from uavrl.amortize.judge import table

    root = Path(__file__).resolve().parent
    with gzip.open(root / "data/amortized_judge.json.gz", "rt") as fh:
        stored = json.load(fh)
    config = JudgeConfig(**stored["config"])
    methods = ["zero_shot", "refined", "search", "blind"]
    summary = summarise(stored["rows"], methods, stored["train"], config)
    doc = (root.parent / "docs/amortized.md").read_text()
    assert table(summary, methods, config) in doc
    z, r = summary["methods"]["zero_shot"], summary["methods"]["refined"]
    assert f"{100 * z['within_2_pct']:.0f} %" in (root.parent / "README.md").read_text()
    readme = " ".join((root.parent / "README.md").read_text().split())
    assert f"{100 * r['within_0.2_pct']:.0f} %" in readme
    be = summary["break_even"]  # the README quotes the break-even counts by wall time
    assert (
        f"after {be['zero_shot']['queries_by_time']} queries (zero-shot) or "
        f"{be['refined']['queries_by_time']} (refined) by wall time"
    ) in readme
    ladder = summary["ladder"]  # and the shares of the search it is measured against
    assert f"CMA-ES stopped at 200 evaluations: {100 * ladder[200]['within_2_pct']:.0f} %" in readme
    assert f"CMA-ES from scratch at 1000: {100 * ladder[1000]['within_0.2_pct']:.0f} %" in readme


def test_a_judgement_is_not_resumed_on_a_changed_policy(trained, tmp_path):
    """The policy files are the judgement's inputs: their digests are recorded, and a resume after one changed
    is refused in one line (its rows would mix two policies)."""
    import shutil

    from helpers import uavrl

    pol = tmp_path / "pol"
    shutil.copytree(trained / "policy", pol)
    out = tmp_path / "judge"
    p = uavrl(
        "amortize", "judge", f"policy={pol}", "heldout=2", "budget=20", "refine=0", f"hydra.run.dir={out}", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    state = torch.load(pol / "policy.pt", weights_only=True)
    key = next(iter(state["actor"]))
    state["actor"][key] = state["actor"][key] + 1.0
    torch.save(state, pol / "policy.pt")
    p = uavrl("amortize", "judge", f"resume={out}", cwd=tmp_path)
    assert p.returncode == 2 and "changed since the run started" in p.stderr, p.stderr
