"""Extending uavrl from outside the package (docs/extending.md): a family, a problem and an agent as plugins.

The plugins live in tests/plugins/ (one module + one YAML each): ``wobble`` (a 3-parameter family),
``mean_outage`` (problem ``min_mean_outage``, YAML ``problem=Pcov``) and ``sac_agent`` (agent ``sac``,
TorchRL's SACLoss). They are loaded the way a user loads theirs: ``UAVRL_PLUGINS`` names the modules
(importable through ``PYTHONPATH``) and ``hydra.searchpath`` adds their config folder; the real entry
points run as subprocesses. The in-process tests import the plugin modules and take their classes
out of the registries again afterwards.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from helpers import entry_process, refused

from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve, user_grid

F64 = torch.float64
TAU = 1000.0  # s: Table 1's flight period, the default curve.tau
PLUGINS = Path(__file__).resolve().parent / "plugins"
SEARCHPATH = f"hydra.searchpath=[file://{PLUGINS / 'conf'}]"
ALL = "wobble,mean_outage,sac_agent"
TINY = ["coverage.grid_n=11", "coverage.dt=10", "env.grid_n=11", "env.dt=10"]
NAMES = ["radius", "depth", "surge"]
DESIGN = [*NAMES, "tau"]  # the plugin's parameters and the flight period the base class adds
INNER_BOX = "curve.box.radius=[300.0,900.0]"
"""Rings of at most 900 m leave the far edge of the 4000 m cell (coverage radius 3124 m) uncovered most
of a lap, so every design in this box has a mean outage > 0 and the problem's objective is not flat."""


def run_entry(
    entry: str, args: list[str], tmp_path: Path, name: str, plugins: str | None = ALL, searchpath: bool = True
) -> tuple[subprocess.CompletedProcess, Path]:
    """``python -m uavrl.<entry> hydra.run.dir=<tmp>/<name> ...`` with the test plugins loadable."""
    out = tmp_path / name
    env = dict(os.environ)
    env.pop("UAVRL_PLUGINS", None)
    if plugins is not None:
        env["UAVRL_PLUGINS"] = plugins
    env["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), *filter(None, [env.get("PYTHONPATH")])])
    p = entry_process(
        entry, f"hydra.run.dir={out}", *([SEARCHPATH] if searchpath else []), *args, cwd=tmp_path, env=env, timeout=300
    )
    return p, out


# ---- in-process: the plugin classes -----------------------------------------------------------------
@pytest.fixture(scope="module")
def plugins():
    """Import the three plugin modules; afterwards drop them from the registries and sys.modules."""
    from uavrl.agents import ALGORITHMS
    from uavrl.physics.curves import CURVES
    from uavrl.problems import PROBLEMS

    sys.path.insert(0, str(PLUGINS))
    try:
        mods = {n: importlib.import_module(n) for n in ALL.split(",")}
        yield mods
    finally:
        sys.path.remove(str(PLUGINS))
        CURVES.pop("wobble", None)
        PROBLEMS.pop("min_mean_outage", None)
        ALGORITHMS.pop("sac", None)
        for n in ALL.split(","):
            sys.modules.pop(n, None)


@pytest.mark.parametrize("spin", ["ccw", "cw"])
@pytest.mark.parametrize("p", [(3000.0, 0.3, 0.3), (4000.0, 0.9, 0.9), (500.0, 0.0, 0.5)])
def test_wobble_derivatives_match_finite_differences(plugins, spin, p):
    # Central differences: velocity error <= h^2/6 |x'''| + dx/h, acceleration <= h^2/12 |x''''| + 4 dx/h^2,
    # with dx the rounding of a position: eps (|x| + |t| |V|) (the sample time t + h is itself rounded).
    # x = r e^{i psi} is a sum of harmonics of omega of order <= LOBES + 1 plus the surge's Bessel
    # sidebands (|J_k(surge)| <= (surge/2)^k / k!), so |x^(n)| <= radius (2 (LOBES + 2) omega)^n bounds it.
    s = Scenario()
    c = make_curve("wobble", s, spin=spin)
    t = torch.tensor([37.3, 260.1, 433.7, 610.9, 999.99, 1712.4], dtype=F64)
    prm = torch.tensor([p], dtype=F64)
    kin = c.kinematics(prm, t, derivatives=True)
    h = 1e-2
    xp, x0, xm = (c.positions(prm, t + d) for d in (h, 0.0, -h))
    vel_fd = (xp - xm) / (2 * h)
    acc_fd = (xp - 2 * x0 + xm) / h**2
    radius, omega = p[0], 2 * math.pi / TAU
    k = 2 * (plugins["wobble"].LOBES + 2) * omega
    speed = float(kin.vel.norm(dim=-1).max())
    dx = torch.finfo(F64).eps * (radius + float(t.max() + h) * speed)
    tol_v = h**2 / 6 * radius * k**3 + dx / h
    tol_a = h**2 / 12 * radius * k**4 + 4 * dx / h**2
    assert float((kin.vel - vel_fd).abs().max()) <= tol_v
    assert float((kin.acc - acc_fd).abs().max()) <= tol_a
    # the bounds are far below the motion itself, so a wrong term cannot hide in them
    assert tol_v < 1e-5 * speed and tol_a < 1e-4 * float(kin.acc.norm(dim=-1).max())


def test_wobble_stays_inside_the_cell(plugins):
    s = Scenario()
    c = make_curve("wobble", s)
    corners = torch.tensor(
        [[r, d, e] for r in (500.0, s.rho) for d in (0.0, 0.9, 0.999) for e in (0.0, 0.999)], dtype=F64
    )
    t = torch.linspace(0.0, 2 * TAU, 4001, dtype=F64)
    r = c.positions(corners, t).norm(dim=-1)  # (B, N, T)
    # r = radius (1 - depth (1 - cos 3 phi)/2) in [radius (1 - depth), radius]; 1e-9 m of rounding
    assert float(r.max()) <= s.rho + 1e-9
    assert bool((r.amax(dim=(1, 2)) <= corners[:, 0] + 1e-9).all())
    assert bool((r.amin(dim=(1, 2)) >= corners[:, 0] * (1 - corners[:, 1]) - 1e-9).all())
    assert float(r.min()) > 0.0
    # the lobes are reached: samples 0.5 s apart land within 0.25 s of each extreme, where r' = 0 and
    # |r''| = (radius depth / 2) (3 omega)^2 < 0.7 m/s^2, so the sampled extremes are within 0.03 m (1 m asked)
    deep = torch.tensor([[s.rho, 0.9, 0.0]], dtype=F64)
    rd = c.positions(deep, t).norm(dim=-1)
    assert float(rd.max()) == pytest.approx(s.rho, abs=1.0) and float(rd.min()) == pytest.approx(0.1 * s.rho, abs=1.0)


@pytest.mark.parametrize(
    "bad,needle",
    [
        ((4001.0, 0.3, 0.3), "curve.radius=4001 is out of range: allowed > 0 and <= scenario.rho = 4000 (m)"),
        ((3000.0, 1.0, 0.3), "curve.depth=1 is out of range: allowed >= 0 and < 1"),
        ((3000.0, 0.3, -0.1), "curve.surge=-0.1 is out of range: allowed >= 0 and < 1"),
    ],
)
def test_wobble_bad_parameters_name_the_field(plugins, bad, needle):
    from uavrl.core.errors import ConfigError

    c = make_curve("wobble", Scenario())
    with pytest.raises(ConfigError) as e:
        c.check_params(torch.tensor([bad], dtype=F64))
    assert needle in str(e.value)


def test_wobble_ring_is_the_oval_ring(plugins):
    # depth = surge = 0 is the ring of the oval family with a = b: same schedule (T_i = i tau/N), same
    # angle 2 pi t/tau, so the same positions up to rounding (1e-9 m on 4000 m), the same eq. (8)
    # samples (power equal to the rounding of a mean of 1000 samples, rel 1e-12) and the same maps
    # (a sample could only flip for a point within rounding of the coverage radius).
    s = Scenario()
    w, o = make_curve("wobble", s), make_curve("oval", s)
    rings = torch.tensor([800.0, 3000.0, 4000.0], dtype=F64)
    pw = torch.stack((rings, torch.zeros(3, dtype=F64), torch.zeros(3, dtype=F64)), -1)
    po = torch.stack((rings, rings), -1)
    t = torch.linspace(0.0, 3 * TAU, 997, dtype=F64)
    assert torch.allclose(w.positions(pw, t), o.positions(po, t), rtol=0.0, atol=1e-9)
    assert torch.allclose(w.average_power(pw), o.average_power(po), rtol=1e-12, atol=0.0)
    spec = CoverageSpec(grid_n=21, dt=2.0)
    ew, eo = evaluate_designs(w, pw, spec=spec), evaluate_designs(o, po, spec=spec)
    assert torch.equal(ew.cov.pc, eo.cov.pc) and torch.equal(ew.cov.tmax, eo.cov.tmax)
    # and a wobble is not a ring: lobes and surge change the power
    wob = torch.tensor([[3000.0, 0.3, 0.3]], dtype=F64)
    assert float(w.average_power(wob)[0]) > float(w.average_power(pw[1:2])[0]) + 1.0


class _StubEnv:
    """What :class:`uavrl.agents.Algorithm` reads of an environment: device, action spec, a fake step."""

    def __init__(self, dim: int = 3) -> None:
        from torchrl.data import Bounded

        self.device = torch.device("cpu")
        self.dim = dim
        self.action_spec_unbatched = Bounded(-1.0, 1.0, shape=(dim,), dtype=torch.float32)

    def batch(self, n: int, seed: int = 0):
        from tensordict import TensorDict

        g = torch.Generator().manual_seed(seed)
        obs = lambda: torch.rand(n, self.dim, generator=g) * 2 - 1  # noqa: E731
        false = torch.zeros(n, 1, dtype=torch.bool)
        return TensorDict(
            {
                "observation": obs(),
                "action": obs(),
                "next": {
                    "observation": obs(),
                    "reward": -torch.rand(n, 1, generator=g),
                    "done": false,
                    "terminated": false.clone(),
                },
            },
            batch_size=[n],
        )

    def fake_tensordict(self):
        return self.batch(1)[0]


def test_sac_greedy_policy_is_deterministic_and_every_group_learns(plugins):
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from uavrl.agents import make_algorithm
    from uavrl.agents.update import Updater
    from uavrl.configuration.config import construct

    sac = plugins["sac_agent"]
    torch.manual_seed(0)
    cfg = construct(sac.SACConfig, {"name": "sac", "hidden": [32, 32]}, "agent")
    env = _StubEnv()
    algo = make_algorithm(cfg, env)
    assert algo.exploration is algo.actor and algo.noise is None
    td = env.batch(64, seed=1).select("observation")
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        a1 = algo.actor(td.clone())
        a2 = algo.actor(td.clone())
    # greedy: the squashed mean tanh(loc) on the [-1, 1] box, the same on every call (float32 rounding)
    assert torch.equal(a1["action"], a2["action"])
    assert torch.allclose(a1["action"], torch.tanh(a1["loc"]), rtol=0.0, atol=1e-6)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        r1, r2 = algo.actor(td.clone())["action"], algo.actor(td.clone())["action"]
    assert not torch.equal(r1, r2) and bool((r1.abs() <= 1).all())

    updater = Updater(algo)
    assert [g.name for g in updater.groups] == ["critic", "actor", "alpha"]
    before = {g.name: [p.detach().clone() for p in g.params] for g in updater.groups}
    target_before = [p.detach().clone() for p in algo.loss.target_qvalue_network_params.flatten_keys().values()]
    losses = updater(env.batch(64, seed=2))
    assert set(losses) == {"critic", "actor", "alpha"} and all(torch.isfinite(v) for v in losses.values())
    for g in updater.groups:
        assert any(not torch.equal(p, q) for p, q in zip(g.params, before[g.name])), g.name
    after = algo.loss.target_qvalue_network_params.flatten_keys().values()
    assert any(not torch.equal(p, q) for p, q in zip(after, target_before))  # soft target update ran
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        a3 = algo.actor(td.clone())["action"]
    assert not torch.equal(a1["action"], a3)  # the actor's step moved the greedy policy the collector uses


# ---- the entry points, as a user runs them --------------------------------------------------------
def test_evaluate_plugin_family(tmp_path):
    csv = tmp_path / "designs.csv"
    csv.write_text("surge,radius,depth\n0.2,3500,0.4\n0,800,0\n")  # columns in any order
    p, out = run_entry(
        "evaluate",
        ["curve=wobble", "curve.spin=cw", f"designs={csv}", "max_plots=1", "coverage.grid_n=11", "coverage.dt=10"],
        tmp_path,
        "ev",
        plugins="wobble",
    )
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 2
    assert [[r[n] for n in NAMES] for r in rows] == [[3500.0, 0.4, 0.2], [800.0, 0.0, 0.0]]
    assert rows == [json.loads(x) for x in p.stdout.strip().splitlines()[-2:]]
    for r in rows:
        assert r["conventions"]["curve"] == "wobble" and r["conventions"]["spin"] == "cw"
        assert r["grid_points"] == int(user_grid(4000.0, 11)[1].sum())
        assert 0.0 <= r["coverage_min"] <= r["coverage_mean"] <= 1.0
    # above the power a UAV in level flight needs at its best speed (99.84 W): every closed flight is
    assert all(r["avg_power_w"] > r["level_flight_min_power_w"] for r in rows)
    assert (out / "design_000_paths.png").is_file() and not (out / "design_001_paths.png").exists()


def _check_problem_result(res: dict, solver: str) -> None:
    assert res["solver"] == solver and res["curve"] == "wobble"
    assert res["problem"]["name"] == "Pcov" and res["problem"]["kind"] == "min_mean_outage"
    assert res["objective_unit"] == "%" and res["problem"]["objective_unit"] == "%"
    assert list(res["design"]) == DESIGN
    best = res["best"]
    assert [best[n] for n in DESIGN] == list(res["design"].values())
    for c in res["candidates"]:
        # the objective is the problem's: 100 (1 - mean P_c), to the rounding of one subtraction
        assert c["objective"] == pytest.approx(100.0 * (1.0 - c["coverage_mean"]), rel=1e-12, abs=1e-12)
        assert c["feasible"] is True  # no power cap
        assert 300.0 <= c["radius"] <= 900.0
    assert best["objective"] > 0.0  # see INNER_BOX
    assert best["objective"] == min(c["objective"] for c in res["candidates"])


def test_scan_plugin_problem_on_plugin_family(tmp_path):
    p, out = run_entry(
        "scan",
        [
            "problem=Pcov",
            "curve=wobble",
            INNER_BOX,
            *TINY,
            "scan.n=5",
            "scan.refine=none",
            "scan.validate=4",
            "scan.polish_top=1",
            "scan.polish_levels=1",
            "scan.zoom_n=3",
        ],
        tmp_path,
        "scan",
        plugins="wobble,mean_outage",
    )
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads((out / "result.json").read_text())
    _check_problem_result(res, "scan_none")
    assert res["evaluations"] == 5**3  # every point of the coarse grid, once
    # the report resolution scores the 4 validated designs, the polish's zoomed grids (scan.polish_top=1:
    # up to 2 seeds, 1 level of at most 3^3 points each) and then the validated and polished designs together
    n_cand = len(res["candidates"])
    assert 4 <= n_cand <= 8 and res["scan"]["polish_seeds"] == 2
    assert 4 + 1 + n_cand <= res["validation_evaluations"] <= 4 + 2 * 3**3 + n_cand


def test_optimize_plugin_problem_on_plugin_family(tmp_path):
    p, out = run_entry(
        "optimize",
        ["optimizer=random", "budget=40", "problem=Pcov", "curve=wobble", INNER_BOX, *TINY],
        tmp_path,
        "opt",
        plugins="wobble,mean_outage",
    )
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads((out / "result.json").read_text())
    _check_problem_result(res, "random")
    assert res["evaluations"] == 40 and res["trace"][-1][0] == 40  # exactly the budget


TRAIN = [
    "train=quick",
    "agent=sac",
    "problem=Pcov",
    "curve=wobble",
    *TINY,
    "agent.batch_size=32",
    "agent.hidden=[32,32]",
    "train.total_frames=128",
    "train.init_random_frames=64",
    "env.n_steps=3",
]


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sac")
    p, out = run_entry("train", TRAIN, tmp, "train")
    return p, out


def test_train_plugin_agent_on_plugin_problem_and_family(sac_run):
    p, out = sac_run
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads((out / "result.json").read_text())
    assert res["solver"] == "sac" and res["curve"] == "wobble"
    assert res["problem"]["name"] == "Pcov" and res["objective_unit"] == "%"
    assert list(res["design"]) == DESIGN and list(res["greedy_final"])[:4] == DESIGN
    assert res["frames"] == 128
    # 128 frames + resets (16 designs at the start and after each 3-step episode: 8 steps each) +
    # greedy episodes (train=quick: eval_every=2 -> one after batch 2, one at the end; a reset + 3 steps)
    assert res["evaluations"] == 128 + 16 * (1 + 8 // 3) + 2 * (1 + 3)
    # updates_per_batch=4 on both batches (64 >= init_random_frames, 64 >= batch_size): all three groups
    assert res["gradient_updates"] == 8 and res["group_steps"] == {"critic": 8, "actor": 8, "alpha": 8}
    assert (out / "checkpoints" / "last.pt").is_file()


def test_resume_plugin_run_with_a_larger_budget(sac_run):
    p, out = sac_run
    assert p.returncode == 0
    q, _ = run_entry("train", [f"resume={out}", "train.total_frames=192"], out.parent, "unused")
    assert q.returncode == 0, q.stderr[-2000:]
    assert json.loads((out / "result.json").read_text())["frames"] == 192


# ---- loading failures: exit 2, one line, nothing written --------------------------------------------
def test_bad_plugin_name_exits_2_with_one_line(tmp_path):
    p, out = run_entry("evaluate", ["curve=wobble"], tmp_path, "bad", plugins="wobble,no_such_plugin_xyz")
    line = refused(p, "evaluate")
    assert "no_such_plugin_xyz" in line and "UAVRL_PLUGINS" in line and "ModuleNotFoundError" in line
    assert not out.exists()


def test_plugin_yaml_without_its_module_exits_2_with_one_line(tmp_path):
    p, out = run_entry("evaluate", ["curve=wobble"], tmp_path, "nomod", plugins=None)
    line = refused(p, "evaluate")
    assert "curve/wobble_schema" in line and "UAVRL_PLUGINS" in line
    assert not out.exists()


def test_plugin_module_without_its_yaml_exits_2_with_one_line(tmp_path):
    p, out = run_entry("evaluate", ["curve=wobble"], tmp_path, "noyaml", plugins="wobble", searchpath=False)
    line = refused(p, "evaluate")
    assert "curve=wobble" in line and "allowed formation, fourier, oval, spiral" in line
    assert not out.exists()


@pytest.mark.parametrize("spin", ["ccw", "cw"])
def test_wobble_positions_only_path_equals_full_kinematics(plugins, spin):
    # A plugin family gets the positions-only coverage path from its declaration alone.
    c = make_curve("wobble", Scenario(), spin=spin)
    prm = torch.tensor([(3000.0, 0.3, 0.3), (500.0, 0.0, 0.5)], dtype=F64)
    t = torch.arange(0.0, 2000.0, 0.9, dtype=F64)
    assert torch.equal(c.positions(prm, t), c.kinematics(prm, t, derivatives=True).pos)


def test_a_plugin_family_gets_per_uav_schedules_from_its_declaration(plugins):
    """``curve.per_uav=[T,theta]`` on the wobble: its own three parameters, then T1..T5 and
    theta1..theta5 (defaults: its T_i = i tau / N, no rotation), then tau; at the defaults the
    positions are the plugin's bit for bit, and a moved offset delays that UAV alone."""
    s = Scenario()
    base, per = make_curve("wobble", s), make_curve("wobble", s, per_uav=["theta", "T"])
    assert per.param_names == (
        *base.param_names[:-1],
        *(f"T{i}" for i in range(1, 6)),
        *(f"theta{i}" for i in range(1, 6)),
        "tau",
    )
    d = per.default_design()
    assert d[0, 3:8].tolist() == [i * 1000.0 / 5 for i in range(1, 6)] and d[0, 8:13].tolist() == [0.0] * 5
    t = torch.linspace(0.0, 2000.0, 999, dtype=F64)
    assert torch.equal(base.positions(base.default_design(), t), per.positions(d, t))
    moved = d.clone()
    moved[0, 4] += 55.0  # T2
    a, b = per.positions(d, t)[0], per.positions(moved, t)[0]
    assert torch.equal(a[[0, 2, 3, 4]], b[[0, 2, 3, 4]])
    assert float((b[1] - per.positions(d, t - 55.0)[0, 1]).abs().max()) < 1e-8
