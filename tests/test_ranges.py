"""The declared ranges of ``scenario.*``, ``plan.*`` and ``cell.*`` walked at their ends: every value a
range admits computes finite numbers or is refused with one line (a ConfigError), never a traceback.

A closed end (``ge``/``le``) is tried as it stands, an open one (``gt``/``lt``) at the nearest float
inside it, an unbounded side at the largest finite float. Each end is tried with each UAV on its own
channel and, where the threshold is a rate over shared channels (gamma_K = 2^(r K) - 1), with every UAV
on one channel: the case whose gamma_K underflowed to 0 for thresholds far below 1.
"""

from __future__ import annotations

import math
import sys
from dataclasses import fields
from typing import Any

import pytest

from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.physics import Scenario
from uavrl.plan.settings import MAX_UAVS, CellSettings, PlanSettings, requirement_rule
from uavrl.core.settings import Rule, field_types

BIG = sys.float_info.max
TINY_RUN = [
    "coverage.grid_n=5",
    "coverage.dt=20",
    "coverage.horizon=100",
    "energy.dt=5",
    "flight.dt=20",
    "curve.tau=100",
]
"""A resolution at which one evaluation is cheap even for the largest fleet the range admits."""


def ends(rule: Rule) -> list[float | int]:
    """The two ends of ``rule``'s range (see the module docstring)."""
    low = rule.ge if rule.ge is not None else math.nextafter(rule.gt, math.inf) if rule.gt is not None else -BIG
    high = rule.le if rule.le is not None else math.nextafter(rule.lt, -math.inf) if rule.lt is not None else BIG
    if rule.integer:
        return [math.ceil(low), math.floor(high)]
    return [low, high]


def numeric_fields(cls: type) -> list[tuple[str, Rule]]:
    """The fields of ``cls`` whose rule bounds a number or a list of numbers."""
    hints = field_types(cls)
    out = []
    for f in fields(cls):
        rule = f.metadata.get("rule")
        if rule is not None and rule.choices is None and (hints[f.name] in (int, float) or rule.bounded):
            out.append((f.name, rule))
    return out


def all_finite(value: Any) -> bool:
    """Whether every number in a (nested) summary is finite."""
    if isinstance(value, dict):
        return all(all_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(all_finite(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return True


def one_line(e: ConfigError) -> None:
    text = str(e)
    assert text and "\n" not in text, text


def computes_or_refuses(scenario: dict[str, Any]) -> dict[str, Any] | None:
    """Evaluate the default design with ``scenario.*`` set to ``scenario`` at :data:`TINY_RUN`; the
    summary (its numbers checked finite), or None when refused with one line. (The values are set on
    the composed config: Hydra parses a list of 10 000 channel labels in about a minute.)"""
    from uavrl import evaluate
    from uavrl.physics import evaluate_designs

    cfg = compose("evaluate", TINY_RUN)
    for k, v in scenario.items():
        cfg.scenario[k] = v
    try:
        plan = evaluate.prepare(cfg)
        phys = plan.phys
        ev = evaluate_designs(phys.curve, plan.params, phys.energy, phys.coverage, phys.device, phys.flight)
        ev.check_reportable(where=lambda r: "", floor=False)
    except ConfigError as e:
        one_line(e)
        return None
    summary = ev.summary(0)
    assert all_finite(summary), (scenario, summary)
    return summary


SCENARIO_ENDS = [(name, x) for name, rule in numeric_fields(Scenario) for x in ends(rule)]


@pytest.mark.parametrize("shared", [False, True], ids=["own_channels", "rate_one_channel"])
@pytest.mark.parametrize("name, x", SCENARIO_ENDS, ids=[f"{n}={x:g}" for n, x in SCENARIO_ENDS])
def test_every_scenario_range_end_computes_or_is_refused_in_one_line(name, x, shared):
    """Guards gamma_K = 2^(r K) - 1 computed as written: at scenario.gamma_db=-300 (rate, one channel)
    r rounds to 0 and R^2 = gamma0 / gamma_K divided by zero."""
    n = int(x) if name == "N" else Scenario.N
    computes_or_refuses({name: x, **({"threshold": "rate", "channels": [0] * n} if shared else {})})


def test_a_rate_threshold_far_below_one_keeps_gamma_k_near_gamma_k_over_n():
    """gamma_K = 2^(r K) - 1 with r = log2(1 + gamma) / N is gamma K / N to first order in gamma (the
    relative error of that expansion is about gamma, 1e-30 here, so 1e-12 is rounding alone)."""
    s = Scenario(threshold="rate", gamma_db=-300.0, channels=(0, 0, 0, 0, 1))
    assert s.gamma_eff == pytest.approx(1e-30 * 2 / 5, rel=1e-12)
    assert s.coverage_radius_sq == pytest.approx(s.gamma0 / (1e-30 * 2 / 5) - s.H**2, rel=1e-12)


def _cells_compute(s: PlanSettings) -> None:
    """Every cell of plan ``s``: its scenario evaluated (one cell per fleet end suffices: the cells
    differ only in the values the plan lists)."""
    from uavrl.plan.assemble import expected_cells

    for cell in expected_cells(s):
        computes_or_refuses(cell.scenario_values())


PLAN_ENDS = [(name, x) for name, rule in numeric_fields(PlanSettings) for x in ends(rule)]


@pytest.mark.parametrize("mode", ["snr", "rate"])
@pytest.mark.parametrize("name, x", PLAN_ENDS, ids=[f"{n}={x:g}" for n, x in PLAN_ENDS])
def test_every_plan_range_end_computes_or_is_refused_in_one_line(name, x, mode):
    base = {
        "uavs": (2,),
        "requirements": (0.1,),
        "channels": (0, 1),
        "rho": (4000.0,),
        "H": (100.0,),
        "caps": (0.0,),
        "families": ("oval",),
        "requirement": mode,
    }
    if mode == "rate":
        base["requirements"] = (1.0,)
    try:
        s = PlanSettings(**{**base, name: (x,)})
    except ConfigError as e:
        one_line(e)
        return
    _cells_compute(s)


@pytest.mark.parametrize("mode", ["snr", "rate"])
@pytest.mark.parametrize("n", [1, 2, MAX_UAVS])
def test_every_requirement_end_computes(mode, n):
    """The ends of plan.requirements (which depend on plan.requirement and the fleets) for one fleet:
    each computes, with each UAV on its own channel and with all on one."""
    for x in ends(requirement_rule(mode, n, n)):
        for k in (0, 1):
            s = PlanSettings(
                uavs=(n,), requirement=mode, requirements=(x,), channels=(k,), caps=(0.0,), families=("oval",)
            )
            _cells_compute(s)


CELL_ENDS = [(name, x) for name, rule in numeric_fields(CellSettings) for x in ends(rule)]


@pytest.mark.parametrize("name, x", CELL_ENDS, ids=[f"{n}={x:g}" for n, x in CELL_ENDS])
def test_every_cell_range_end_gives_a_scenario_or_is_refused_in_one_line(name, x):
    try:
        cell = CellSettings(**{name: x})
    except ConfigError as e:
        one_line(e)
        return
    try:
        s = Scenario(**cell.scenario_values())
    except ConfigError as e:
        one_line(e)
        return
    assert all(math.isfinite(v) for v in (s.gamma_eff, s.coverage_radius_sq, s.level_flight_min_power))


def test_a_rate_beyond_the_snr_range_is_refused_in_one_line():
    """Guards expm1(r N ln 2) computed before any range check: at r = 1000 bit/s/Hz it overflowed
    (OverflowError); the SNR 2^(r N) - 1 must lie within scenario.gamma_db's range."""
    high = requirement_rule("rate", 8, 8).le
    assert high == pytest.approx(math.log2(1e30) / 8, rel=1e-12)  # 300 dB = 10^30 over 8 own channels
    for x in (1000.0, high * (1 + 1e-9)):
        with pytest.raises(ConfigError, match=r"^cell.requirement=\S+ is out of range: allowed .* for N = 8 UAVs"):
            CellSettings(N=8, mode="rate", requirement=x)
    with pytest.raises(ConfigError, match=r"^plan.requirements=1000 is out of range: allowed .* for N = 1 .. 8"):
        PlanSettings(requirement="rate", requirements=(1000.0,))
