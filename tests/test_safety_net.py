"""Safety net: each test here fails if one realistic one-line bug is planted in the core.

The bug each test guards against is named in its docstring ("Catches: ..."). Everything is checked
against numbers the test computes itself (closed forms, integer lattices, the TorchRL pieces'
documented behaviour), never against the code under test; tolerances come from the numerics and
are stated where they are used.
"""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
import torch
from helpers import TRAIN_QUICK

from uavrl.configuration.config import compose
from uavrl.solvers.objective import Objective, search_spec
from uavrl.physics import CoverageSpec, Scenario, coverage, evaluate_designs, make_curve, outage_maps, user_grid
from uavrl.physics import reference
from uavrl.physics.coverage import sample_times, window_length
from uavrl.train import prepare

F64 = torch.float64
TAU = 1000.0  # s: Table 1's flight period, the default curve.tau
# train=quick cut down to a few seconds (as in tests/test_train.py)
TINY = [*TRAIN_QUICK, "logger=csv"]


def objective_for(*overrides: str):
    """The plan and the shared objective of ``uavrl.train`` at a cheap training resolution."""
    plan = prepare(compose("train", ["env.grid_n=11", "env.dt=10", *overrides]))
    return plan, Objective(plan.phys, plan.problem, search_spec(plan.phys, plan.env))


@pytest.fixture(scope="module")
def p1():
    return objective_for("problem=P1")


def train_cli(args: list[str], out, timeout: float = 300) -> subprocess.CompletedProcess:
    """``uavrl.train`` into ``out``, in this process (:func:`helpers.uavrl`)."""
    from helpers import uavrl

    return uavrl("train", f"hydra.run.dir={out}", *args, cwd=out.parent, timeout=timeout)


# ---- 1. the reward's sign -----------------------------------------------------------------------
def test_reward_is_minus_scale_times_objective(p1):
    """Catches: ``r = +reward_scale * objective`` in uavrl/problems/base.py Problem.reward."""
    plan, obj = p1
    problem = plan.problem
    # crafted scores: exact in binary floating point up to the product's rounding (rtol 1e-15)
    objective = torch.tensor([100.0, 250.0, 101.5], dtype=F64)
    scores = {
        "objective": objective,
        "feasible": torch.ones(3, dtype=torch.bool),
        "avg_power_w": objective,
        "tmax_worst_s": torch.zeros(3, dtype=F64),
    }
    r = problem.reward(scores)
    assert torch.allclose(r, -problem.config.reward_scale * objective, rtol=1e-15, atol=0)
    assert torch.argmax(r) == torch.argmin(objective)  # the better design earns the higher reward
    # real designs through the environment: the reward of every step is -scale x the scored objective
    from uavrl.envs import DesignEnv

    env = DesignEnv(obj, start="random", batch_size=(4,), seed=3)
    td = env.reset()
    td["action"] = torch.zeros(4, 2)
    nxt = env.step(td)["next"]
    expect = (-problem.config.reward_scale * nxt["objective"]).to(torch.float32)
    assert torch.equal(nxt["reward"], expect)
    assert int(nxt["reward"].argmax()) == int(nxt["objective"].argmin())


def test_outage_reward_prefers_shorter_outages():
    """Catches the sign bug for the min_outage problems too (P3a: reward_scale 0.1 per s)."""
    plan = prepare(compose("train", ["problem=P3a", "env.grid_n=11", "env.dt=10"]))
    tmax = torch.tensor([58.7, 208.4], dtype=F64)
    scores = {
        "objective": tmax,
        "feasible": torch.ones(2, dtype=torch.bool),
        "avg_power_w": torch.tensor([6732.9, 102.2], dtype=F64),
        "tmax_worst_s": tmax,
    }
    r = plan.problem.reward(scores)
    assert torch.allclose(r, -0.1 * tmax, rtol=1e-15, atol=0) and r[0] > r[1]


# ---- 2. P4's penalty ----------------------------------------------------------------------------
def test_p4_penalty_rises_with_points_over_the_cap():
    """Catches: ``power - lambda_c * violations`` (or dropping the violations) in
    uavrl/problems/paper_problems.py MinPowerOutageCap.reward_objective."""
    plan, obj = objective_for("problem=P4", "problem.lambda_c=2.5", "problem.t_th=16")
    problem = plan.problem
    power = torch.tensor([100.0, 100.0, 100.0, 90.0], dtype=F64)
    viol = torch.tensor([0.0, 3.0, 7.0, 7.0], dtype=F64)
    scores = {
        "objective": power,
        "feasible": viol == 0,
        "avg_power_w": power,
        "tmax_worst_s": torch.tensor([16.0, 30.0, 40.0, 40.0], dtype=F64),
        "violations": viol,
    }
    ro = problem.reward_objective(scores)
    assert torch.equal(ro, power + 2.5 * viol)  # 100 + 2.5 k: exact in binary
    r = problem.reward(scores)
    assert bool((r[:3].diff() < 0).all())  # same power: each point over the cap costs reward
    assert r[3] > r[2]  # same violations: less power is better
    # on real evaluations the violations are the grid points whose T_max exceeds the cap
    params = torch.tensor([[0.77, 13.4163], [0.5, 40.0], [1.1, 3.0]], dtype=F64)
    ev = evaluate_designs(plan.phys.curve, params, plan.phys.energy, obj.spec)
    sc = problem.score(ev)
    count = (ev.cov.tmax > 16.0 + 1e-9).sum(-1).to(F64)
    assert torch.equal(sc["violations"], count) and bool((count > 0).any())
    assert torch.allclose(problem.reward(sc), -0.01 * (ev.avg_power_w + 2.5 * count), rtol=1e-15, atol=0)


# ---- 3. the action's step -----------------------------------------------------------------------
def test_action_moves_a_parameter_by_step_times_half_its_box(p1):
    """Catches: a missing ``/ 2`` (or ``* step``) in uavrl/envs/design_env.py DesignEnv._step, an
    unclamped action, or a design left outside the box."""
    from uavrl.envs import DesignEnv

    _, obj = p1
    lo = torch.tensor([0.3, 0.0], dtype=F64)  # conf/curve/spiral.yaml box: k [0.3, 1.2], zeta [0, 70]
    hi = torch.tensor([1.2, 70.0], dtype=F64)
    start = torch.tensor([0.77, 13.4163], dtype=F64)
    action = torch.tensor([[1.0, 0.0], [0.0, -1.0], [0.5, -0.25], [3.0, -7.0]])
    for step in (0.1, 0.25):
        env = DesignEnv(obj, step=step, start="fixed", start_params=start, batch_size=(4,))
        td = env.reset()
        assert torch.equal(td["params"], torch.cat((start, torch.tensor([TAU], dtype=F64))).expand(4, 3))
        td["action"] = action
        full = env.step(td)["next", "params"]
        assert torch.equal(full[:, 2], torch.full((4,), TAU, dtype=F64))  # tau is not searched: it never moves
        got = full[:, :2]
        # an action beyond [-1, 1] counts as +-1 (row 3 equals row 0 in k)
        expect = start + action.to(F64).clamp(-1, 1) * step * (hi - lo) / 2
        # float64 sums of numbers below 100: rounding ~1e-14, far below the smallest move (0.0112)
        assert torch.allclose(got, expect, rtol=0, atol=1e-12), (step, got, expect)
        assert got[0, 0] - start[0] == pytest.approx(step * 0.45, abs=1e-12)
    # a step that would leave the box ends on its edge
    env = DesignEnv(obj, step=2.0, start="fixed", start_params=start, batch_size=(2,))
    td = env.reset()
    td["action"] = torch.tensor([[1.0, -1.0], [-1.0, 1.0]])
    got = env.step(td)["next", "params"]
    assert torch.equal(got, torch.tensor([[1.2, 0.0, TAU], [0.3, 70.0, TAU]], dtype=F64))
    assert torch.equal(env.step(td)["next", "observation"], torch.tensor([[1.0, -1.0], [-1.0, 1.0]]))


# ---- 4. truncation ------------------------------------------------------------------------------
@pytest.mark.parametrize("n_steps", [1, 3, 4])
def test_episode_truncates_after_exactly_n_steps(p1, n_steps):
    """Catches: ``StepCounter(max_steps=n_steps + 1)`` (or ``- 1``) in uavrl/envs/design_env.py make_env."""
    from uavrl.envs import make_env

    _, obj = p1
    env = make_env(obj, n_steps=n_steps, batch=2)
    T = 2 * n_steps + 2
    td = env.rollout(T, break_when_any_done=False)
    ends = torch.zeros(2, T, 1, dtype=torch.bool)
    ends[:, n_steps - 1 :: n_steps] = True  # the n-th, 2n-th, ... step ends the episode
    assert torch.equal(td["next", "truncated"], ends)
    assert torch.equal(td["next", "done"], ends)
    assert not bool(td["next", "terminated"].any())
    counts = torch.arange(T) % n_steps  # steps taken before each step: restarts at 0 after a reset
    assert torch.equal(td["step_count"][..., 0], counts.expand(2, T))


# ---- 5. the policy delay ------------------------------------------------------------------------
def _snapshot(params) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1).clone() for p in params.flatten_keys().values()])


@pytest.mark.parametrize("agent,delay", [("td3", 1), ("td3", 2), ("td3", 3), ("ddpg", 1)])
def test_actor_steps_once_every_policy_delay_updates(p1, agent, delay):
    """Catches: ``every=1`` for the actor in uavrl/agents/td3.py TD3.groups, or an off-by-one turn
    (``(count - 1) % every``) in uavrl/agents/update.py Updater.__call__."""
    from uavrl.agents import ALGORITHMS, make_algorithm
    from uavrl.agents.update import Updater
    from uavrl.envs import make_env

    _, obj = p1
    torch.manual_seed(0)
    env = make_env(obj, n_steps=3, batch=4)
    extra = {"policy_delay": delay} if agent == "td3" else {}
    config = ALGORITHMS[agent].Config(name=agent, hidden=(8, 8), batch_size=8, **extra)
    algo = make_algorithm(config, env)
    batch = env.rollout(3, break_when_any_done=False).reshape(-1)
    updater = Updater(algo)
    calls = {g.name: [] for g in updater.groups}
    for g, opt in zip(updater.groups, updater.optimizers):  # count real optimiser steps, not bookkeeping
        opt.register_step_post_hook(lambda o, a, k, name=g.name: calls[name].append(updater.count))
    loss = algo.loss
    value_params = loss.qvalue_network_params if agent == "td3" else loss.value_network_params
    n = 7
    changed = []
    for i in range(1, n + 1):
        before = _snapshot(loss.actor_network_params), _snapshot(loss.target_actor_network_params)
        critic_before = _snapshot(value_params)
        updater(batch)
        after = _snapshot(loss.actor_network_params), _snapshot(loss.target_actor_network_params)
        assert not torch.equal(critic_before, _snapshot(value_params)), f"critic did not move at update {i}"
        moved = [not torch.equal(b, a) for b, a in zip(before, after)]
        assert moved[0] == moved[1], f"actor and its target must move together (update {i})"
        changed.append(moved[0])
    turns = [i for i in range(1, n + 1) if i % delay == 0]
    assert calls == {"critic": list(range(1, n + 1)), "actor": turns}
    assert [i for i, c in zip(range(1, n + 1), changed) if c] == turns
    assert updater.steps == {"critic": n, "actor": n // delay}


def test_policy_delay_zero_is_refused(tmp_path):
    """Catches: dropping ``ge=1`` from TD3Config.policy_delay (a zero delay would divide by zero)."""
    from helpers import refused

    out = tmp_path / "run"
    p = train_cli(["agent.policy_delay=0"], out, timeout=120)
    refused(p, "train", "agent.policy_delay=0 is out of range")
    assert not out.exists()


# ---- 6. eq. (16) averaged over q ------------------------------------------------------------------
def eq16_terms(s: Scenario) -> tuple[float, float, float]:
    """Eq. (16), P(q) = tau/(2 pi q) (c2 + 16 pi^4 q^2 (c2 + c1 g^2 q^2) / (g^2 tau^4)), is
    A/q + B q + C q^3 with these A, B, C."""
    return (TAU * s.c2 / (2 * math.pi), 8 * math.pi**3 * s.c2 / (s.g**2 * TAU**3), 8 * math.pi**3 * s.c1 / TAU**3)


def eq16_mean(s: Scenario, a: float, b: float) -> float:
    """(1/(b-a)) int_a^b (A/q + B q + C q^3) dq = (A ln(b/a) + B (b^2-a^2)/2 + C (b^4-a^4)/4) / (b-a)."""
    A, B, C = eq16_terms(s)
    return (A * math.log1p((b - a) / a) + B * (b * b - a * a) / 2 + C * (b**4 - a**4) / 4) / (b - a)


def midpoint_bound(s: Scenario, a: float, b: float, n: int) -> float:
    """Bound of the composite midpoint rule's error for the mean over [a, b] with n cells of width h:
    sum_i h^3/24 max_cell f'' / (b - a), where f'' = 2A/q^3 + 6Cq <= 2A/q_lo^3 + 6C q_hi on a cell."""
    A, _, C = eq16_terms(s)
    h = (b - a) / n
    lo = a + h * np.arange(n)
    return float(np.sum(h**3 / 24 * (2 * A / lo**3 + 6 * C * (lo + h)))) / (b - a)


DIVIDES = [
    (2510.0, 4000.0, 1.0),
    (3351.0, 4000.0, 1.0),
    (689.45, 3000.15, 0.5),
    (50.0, 4000.0, 1.0),
    (100.0, 200.0, 10.0),
    (10.0, 4000.0, 0.25),
    (3999.0, 4000.0, 2.0),
]


@pytest.mark.parametrize(
    "a,b,dt",
    [
        *DIVIDES,
        (2510.0, 4000.0, 0.3),  # 0.3 s does not divide tau/4: 834 equal steps of 0.2998 s
    ],
)
def test_eq16_mean_equals_its_closed_form(scenario, a, b, dt):
    """Catches: end points instead of midpoints, q scaled over tau instead of tau/4, or a wrong term
    in oval_power_eq16 (uavrl/physics/curves/oval.py Oval.average_power, method eq16)."""
    ov = make_curve("oval", scenario)
    got = float(ov.average_power(torch.tensor([[a, b]], dtype=F64), "eq16", dt))
    exact = eq16_mean(scenario, a, b)
    n = round(TAU / 4 / dt)  # q-cells of width (b - a) dt / (tau/4)
    # f is convex (f'' > 0), so the midpoint rule lies below the mean, by at most the bound;
    # 1e-12 relative covers the rounding of both sides (the closed form's A ln(b/a)/(b-a) included)
    slack = 1e-12 * exact
    assert -slack <= exact - got <= midpoint_bound(scenario, a, b, n) + slack, (exact, got)


# ---- 7. the oval's exact power against eq. (8) integrated independently ---------------------------
FD_STEP = 0.05  # s: 5-point central differences; truncation ~ (omega dt)^4, rounding ~ 5 eps r / dt^2


def power_fd(curve, params: torch.Tensor, t: torch.Tensor, s: Scenario) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. (8) for UAV 0 at times t from finite-difference velocity and acceleration of its
    positions, and its m A.V part."""
    x = [curve.positions(params, t + k * FD_STEP)[:, 0] for k in (-2, -1, 0, 1, 2)]
    V = (x[0] - 8 * x[1] + 8 * x[3] - x[4]) / (12 * FD_STEP)
    A = (-x[0] + 16 * x[1] - 30 * x[2] + 16 * x[3] - x[4]) / (12 * FD_STEP**2)
    v2 = (V * V).sum(-1)
    v = v2.sqrt()
    av = (A * V).sum(-1)
    kinetic = s.m * av
    return s.c1 * v**3 + s.c2 / v * (1 + ((A * A).sum(-1) - av**2 / v2) / s.g**2) + kinetic, kinetic


def lap_integral(curve, params: torch.Tensor, s: Scenario, dt: float) -> tuple[torch.Tensor, ...]:
    """Mean of eq. (8) over one lap by Gauss-Legendre on each smooth quarter (25 panels x 8 nodes),
    the mean of its m A.V part, and E, the leading Euler-Maclaurin term of the midpoint rule's
    error at ``dt``: integral - midpoint sum = dt^2/24 sum_quarters [P'(end) - P'(start)] + O(dt^4)."""
    t0 = float(
        curve.offsets(curve.complete(params).reshape(-1, curve.dim))[0].reshape(-1)[0]
    )  # UAV 0's start: its quarters begin at t0 + j tau/4
    q = TAU / 4
    x, w = np.polynomial.legendre.leggauss(8)
    panel = q / 25
    nodes = torch.tensor(np.concatenate([j * panel + (x + 1) / 2 * panel for j in range(25)]), dtype=F64)
    weights = torch.tensor(np.tile(w * panel / 2, 25), dtype=F64)
    # P' at a quarter's ends from the quadratic through P(h), P(2h), P(3h) inside it (error O(h^2 P'''));
    # the 5-point stencil reaches 2 FD_STEP = 0.1 s < h, so no join is crossed
    h = 0.2
    ends = torch.tensor([h, 2 * h, 3 * h, q - 3 * h, q - 2 * h, q - h], dtype=F64)
    total, kin, slope = 0.0, 0.0, 0.0
    for j in range(4):
        p, k = power_fd(curve, params, t0 + j * q + nodes, s)
        total, kin = total + (p * weights).sum(-1), kin + (k * weights).sum(-1)
        pe, _ = power_fd(curve, params, t0 + j * q + ends, s)
        start = (-2.5 * pe[:, 0] + 4 * pe[:, 1] - 1.5 * pe[:, 2]) / h
        end = (2.5 * pe[:, 5] - 4 * pe[:, 4] + 1.5 * pe[:, 3]) / h
        slope = slope + end - start
    return total / TAU, kin / TAU, dt**2 / 24 * slope / TAU


OVALS = torch.tensor(
    [[2510.0, 4000.0], [689.45, 3000.15], [50.0, 4000.0], [0.0, 4000.0], [3000.0, 3000.0], [10.0, 100.0]], dtype=F64
)


@pytest.mark.parametrize("traverse,schedule", [("jump", "delay"), ("jump", "rotate"), ("continuous", "delay")])
@pytest.mark.parametrize("dt", [1.0, 2.0, 3.0])  # 3 s divides neither a quarter nor the lap
def test_oval_exact_power_equals_integral_of_eq8(scenario, traverse, schedule, dt):
    """Catches: m A.V dropped (``kinetic=False``) in Curve._exact_power, the jump traverse's radius
    reversed on quarters 2 and 4, or end-point sampling (uavrl/physics/curves/oval.py, base.py)."""
    ov = make_curve("oval", scenario, traverse=traverse, schedule=schedule)
    got = ov.average_power(OVALS, "exact", dt)
    ref, kinetic, err = lap_integral(ov, OVALS, scenario, dt)
    # The code's midpoint sum = ref - E + O(dt^4), the O(dt^4) term ~ dt^2 |P'''|/|P'| of E. E is
    # estimated from second-order one-sided slopes (0.2 s): allow 10 % of it; 1e-8 W covers the
    # reference's rounding (finite differences of positions ~4000 m: ~2e-9 W on the ring a = b).
    assert torch.all((got - (ref - err)).abs() <= 0.1 * err.abs() + 1e-8), (got - ref, err)
    # The reference holds m A.V, which does not cancel for jump: A.V = r' r psi'^2 and every
    # quarter runs a -> b, gaining m psi'^2 (b^2 - a^2)/2 of kinetic energy, 4 times a lap
    # (7.66 W for Oval 2); for continuous, quarters 2 and 4 give it back.
    a, b = OVALS[:, 0], OVALS[:, 1]
    gain = 4 * scenario.m * (2 * math.pi / TAU) ** 2 * (b**2 - a**2) / 2 / TAU
    expect = gain if traverse == "jump" else torch.zeros_like(gain)
    assert torch.allclose(kinetic, expect, rtol=1e-6, atol=1e-6), (kinetic, expect)
    assert float(gain[0]) == pytest.approx(7.66, abs=0.01)


# ---- 8. the torch coverage backend on exact-rim lattices ------------------------------------------
@pytest.mark.parametrize("seed", [0])
@pytest.mark.parametrize("levels", [None, (1,), (7,), (64, 16, 4), (60, 12, 3, 1), (512, 8)])
def test_torch_backend_on_exact_rim_lattice(seed, levels):
    """Catches: ``d2 < radius_sq`` instead of ``<=`` at the last level of _Hierarchy.refine or in
    _covered_dense (the tail), uavrl/physics/coverage.py."""
    g = torch.Generator().manual_seed(seed)
    # integer lattice walks with R^2 = 25: many samples at d^2 == R^2 exactly (3-4-5 triangles)
    xy = torch.cumsum(torch.randint(-2, 3, (3, 3, 203, 2), generator=g).to(F64), dim=2)
    ax = torch.arange(-12.0, 13.0, dtype=F64)
    pts = torch.cartesian_prod(ax, ax).flip(-1)
    d2 = ((pts[None, :, None, None] - xy[:, None]) ** 2).sum(-1)
    assert int((d2 == 25.0).sum()) > 1000  # the lattice does put samples exactly on the rim
    for wrap in (False, True):
        pc, tmax = outage_maps(xy, pts, 25.0, 1.0, wrap, levels=levels, backend="torch")
        for b in range(xy.shape[0]):
            ref_pc, ref_tmax = reference.outage_maps_numpy(xy[b].numpy(), pts.numpy(), 25.0, 1.0, wrap)
            np.testing.assert_array_equal(pc[b].numpy(), ref_pc)
            np.testing.assert_array_equal(tmax[b].numpy(), ref_tmax)


# ---- 9. the grid's rim points ---------------------------------------------------------------------
@pytest.mark.parametrize("n,rim", [(27, 12), (53, 12), (101, 20), (131, 36)])
def test_grid_keeps_exactly_the_points_of_the_disk(n, rim):
    """Catches: ``r <= rho`` without the 1e-9 tolerance in uavrl/physics/coverage.py user_grid (at
    n = 27, 53 and 131 linspace lands 8 rim points a hair outside the disk)."""
    rho = 4000.0
    pts, mask = user_grid(rho, n)
    c = (n - 1) // 2  # grid point (ix, iy) sits at rho ((ix - c)/c, (iy - c)/c)
    i = torch.arange(n) - c
    iy, ix = torch.meshgrid(i, i, indexing="ij")
    inside = ix**2 + iy**2 <= c * c  # integers: exact
    assert torch.equal(mask, inside)
    assert int(((ix**2 + iy**2 == c * c) & mask).sum()) == rim
    expect = torch.stack((ix[inside], iy[inside]), -1).to(F64) * rho / c
    assert torch.allclose(pts, expect, rtol=0, atol=1e-9)


# ---- 10. the steady window ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name,opts,period_taus",
    [
        ("spiral", {"wrap": "period4"}, 4),
        ("spiral", {"wrap": "period2"}, 2),
        ("spiral", {"wrap": "sawtooth"}, 1),
        ("oval", {"schedule": "delay", "traverse": "continuous"}, 1),
        ("oval", {"schedule": "both", "traverse": "jump"}, 1),
    ],
)
def test_steady_window_spans_the_whole_period(scenario, name, opts, period_taus):
    """Catches: window_length / sample_times using tau for ``steady``, or a wrong period
    (e.g. Spiral.LEGS period4 -> 2) in uavrl/physics/coverage.py and curves/."""
    curve = make_curve(name, scenario, **opts)
    period = period_taus * TAU
    # the motion really repeats after `period` and not after half of it
    t = torch.linspace(1.0, 997.0, 50, dtype=F64)
    params = torch.tensor([[0.77, 13.4163]] if name == "spiral" else [[2510.0, 4000.0]], dtype=F64)
    assert torch.allclose(curve.positions(params, t + period), curve.positions(params, t), atol=1e-6)
    if period_taus > 1:
        assert not torch.allclose(curve.positions(params, t + period / 2), curve.positions(params, t), atol=1.0)
    spec = CoverageSpec(grid_n=11, dt=10.0, window="steady", backend="native")
    assert window_length(curve, spec) == period
    times, wrap = sample_times(curve, spec)
    assert wrap and torch.equal(times, torch.arange(0.0, period, 10.0, dtype=F64))
    res = coverage(curve, params, spec)
    xy = curve.positions(params, torch.arange(0.0, period, 10.0, dtype=F64))[0].numpy()
    pc, tmax = reference.outage_maps(xy, res.points.numpy(), scenario.coverage_radius_sq, 10.0, True)
    np.testing.assert_array_equal(res.pc[0].numpy(), pc)
    np.testing.assert_array_equal(res.tmax[0].numpy(), tmax)
    tau_spec = CoverageSpec(grid_n=11, dt=10.0, window="horizon")
    assert window_length(curve, tau_spec) == TAU and not sample_times(curve, tau_spec)[1]


# ---- 11 and 12. evaluations counted from the data; the noise schedule in a real run ---------------
def test_evaluations_are_counted_from_the_collected_data(tmp_path, monkeypatch):
    """Catches: a missing ``tracker.count`` of the unseen last resets (uavrl/train.py run), reset
    states skipped in uavrl/solvers/training_parts.py track, a reset that evaluates every row
    (DesignEnv._reset), or a wrong evaluations_after; and (item 12) ``algo.anneal`` not fed the
    frames of each batch."""
    import uavrl.agents
    import uavrl.envs
    from uavrl.envs.design_env import make_env as real_make_env
    from uavrl.shell.runs import RunFolder
    from uavrl.train import run
    from uavrl.solvers.training_parts import evaluations_after

    envs, algos = [], []

    def make_env(*a, **k):
        env = real_make_env(*a, **k)
        envs.append(env)
        return env

    real_make_algorithm = uavrl.agents.make_algorithm

    def make_algorithm(*a, **k):
        algos.append(real_make_algorithm(*a, **k))
        return algos[-1]

    monkeypatch.setattr(uavrl.envs, "make_env", make_env, raising=False)
    monkeypatch.setattr(uavrl.agents, "make_algorithm", make_algorithm)
    # 4 designs, 3 steps a batch, 4 batches: every episode of 3 steps ends at a batch's last step,
    # so the resets after the very last step are evaluated without being collected
    b, fpb, n_steps, eval_every, frames = 4, 12, 3, 2, 48
    cfg = compose(
        "train",
        [
            "problem=P1",
            *TINY,
            f"env.batch_size={b}",
            f"env.n_steps={n_steps}",
            f"train.frames_per_batch={fpb}",
            f"train.total_frames={frames}",
            "train.init_random_frames=24",
            f"train.eval_every={eval_every}",
            "train.updates_per_batch=2",
            "agent.batch_size=16",
            "agent.hidden=[16,16]",
            "agent.sigma=0.5",
            "agent.sigma_end=0.1",
            "agent.sigma_anneal_frames=96",
            "logger=none",
            "coverage.grid_n=11",
            "coverage.dt=10",
        ],
    )
    plan = prepare(cfg)
    folder = RunFolder.create(tmp_path / "run", key="hydra.run.dir", config_yaml="", info={}, unique=False)
    assert run(plan, folder, False) == 0
    result = json.loads((folder.path / "result.json").read_text())
    batches = frames // fpb
    expect = evaluations_after(batches, fpb, b, n_steps, eval_every)
    # by hand: 48 frames; 4 resets at the start and after each of the 4 episodes; greedy episodes
    # after batches 2 and 4 and at the end, each a reset and 3 steps
    assert expect == 48 + 4 * (1 + 12 // 3) + (4 // 2 + 1) * (3 + 1)
    assert len(envs) == 2  # the training environment and the greedy one, each one DesignEnv here
    counted = sum(e.base_env.evaluations for e in envs)
    assert result["frames"] == frames
    assert result["evaluations"] == expect == counted
    # 12: 48 frames of a linear schedule 0.5 -> 0.1 over 96 frames: halfway, 0.3 (float32 steps)
    assert algos[0].exploration_sigma() == pytest.approx(0.3, abs=1e-5)


def test_exploration_noise_anneals_as_configured(p1):
    """Catches: sigma_end or sigma_anneal_frames not passed through (uavrl/agents/base.py
    make_exploration), or anneal() stepping once instead of once per frame."""
    from tensordict.nn import InteractionType, set_interaction_type

    from uavrl.agents import TD3Config, make_algorithm
    from uavrl.envs import make_env

    _, obj = p1
    torch.manual_seed(0)
    env = make_env(obj, n_steps=3, batch=4)
    algo = make_algorithm(TD3Config(hidden=(8, 8), sigma=0.15, sigma_end=0.05, sigma_anneal_frames=60), env)
    td = env.reset()

    def noise_std() -> float:
        # 4000 draws of the noise the exploration policy adds to the greedy action; the actor's
        # action is near 0, so the clamp to [-1, 1] (over 4 sigma away) leaves the draws untouched
        with torch.no_grad(), set_interaction_type(InteractionType.RANDOM):
            base = algo.actor(td.clone())["action"]
            draws = torch.stack([algo.exploration(td.clone())["action"] - base for _ in range(500)])
        assert float(base.abs().max()) + 4 * 0.15 < 1.0
        return float(draws.std())

    # the std of 4000 normal draws is within 5 x 1/sqrt(2 x 4000) = 5.6 % of sigma
    # linear from 0.15 to 0.05 over 60 frames, then constant
    for frames, sigma in ((0, 0.15), (30, 0.1), (15, 0.075), (14, 0.15 - 0.1 * 59 / 60), (1, 0.05), (100, 0.05)):
        algo.anneal(frames)
        assert algo.exploration_sigma() == pytest.approx(sigma, abs=1e-6)
        assert noise_std() == pytest.approx(sigma, rel=0.056)


# ---- whole runs through the CLI ---------------------------------------------------------------------
def test_parallel_env_training_completes(tmp_path):
    """env.num_workers=2 (a TorchRL ParallelEnv of two processes) runs a whole training."""
    out = tmp_path / "run"
    p = train_cli(
        [
            "problem=P1",
            *TINY,
            "env.num_workers=2",
            "env.batch_size=4",
            "train.frames_per_batch=16",
            "train.total_frames=64",
            "train.init_random_frames=32",
            "agent.batch_size=16",
        ],
        out,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads((out / "result.json").read_text())
    assert res["frames"] == 64
    assert res["evaluations"] == 64 + 4 * (1 + 16 // 3) + (4 // 2 + 1) * (3 + 1)


@pytest.mark.slow
def test_compiled_update_training_completes(tmp_path):
    """compile.enabled=true (torch.compile of the update step) runs a whole training (~50 s on CPU)."""
    out = tmp_path / "run"
    p = train_cli(["problem=P1", *TINY, "compile.enabled=true"], out, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads((out / "result.json").read_text())
    assert res["frames"] == 128 and res["gradient_updates"] > 0


# ---- the default configuration's numbers --------------------------------------------------------
def test_default_configuration_reproduces_documented_p1_numbers():
    """docs/physics.md: the paper's P1 design (k = 0.77, zeta = 13.4163) gives 102.2 W (cycle,
    energy.dt = 1 s) and a worst T_max of 208.4 s at grid 101, coverage.dt 0.1 s (window horizon, 1000 s)."""
    from uavrl.configuration.experiment import build_physics

    phys = build_physics(compose("evaluate", []))
    assert phys.design.tolist() == [[0.77, 13.4163, 1000.0]]  # k, zeta, tau (Table 1)
    ev = evaluate_designs(phys.curve, phys.design, phys.energy, phys.coverage)
    s = ev.summary(0)
    expect = {
        "curve": "spiral",
        "wrap": "period4",
        "energy_method": "cycle",
        "energy_dt_s": 1.0,
        "coverage_window": "horizon",
        "coverage_horizon_s": 1000.0,
        "coverage_dt_s": 0.1,
        "grid_n": 101,
        "hole_threshold": 0.9,
    }
    assert {k: s["conventions"].get(k) for k in expect} == expect
    assert round(s["avg_power_w"], 1) == 102.2  # quoted to 0.1 W
    assert s["tmax_worst_s"] == pytest.approx(208.4, abs=1e-9)  # a whole number of 0.1 s samples
    assert s["grid_points"] == 7845
