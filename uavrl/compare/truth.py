"""Each case's ground truth: the scan's job, the best of the runs (``best_known``) or the certified
closed form (``certified``)."""

from __future__ import annotations


from uavrl.configuration.config import compose, settings
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import CaseSettings
from uavrl.reporting.records import SolverResult
from uavrl.compare.settings import BEST_KNOWN, CERTIFIED


def truth_kind(case: str, argv: list[str]) -> str:
    """``case.truth`` of ``case`` under the comparison's overrides ``argv``: ``scan``, ``best_known``
    or ``certified``."""
    return settings(CaseSettings, compose("compare", [*argv, f"case={case}"]).case, "case").truth


def best_known(runs: dict[str, list[SolverResult]]) -> SolverResult | None:
    """The ground truth of a ``best_known`` case: the best validated result (report resolution) of
    every solver and seed in ``runs`` (solver -> results): a feasible one before any infeasible,
    then the lowest objective (every problem minimises), for infeasible ones the least worst T_max;
    ties keep the first (solvers in order, seeds in order). None without any result. It carries
    ``known_from`` (``"<solver> seed <s>"``) and ``truth_kind`` :data:`BEST_KNOWN`."""
    every = [(solver, r) for solver, rs in runs.items() for r in sorted(rs, key=lambda r: r.seed or 0)]
    if not every:
        return None

    def rank(item: tuple[str, SolverResult]) -> tuple[int, float]:
        r = item[1]
        return (0, r.best.objective) if r.feasible else (1, r.best.tmax_worst_s)

    solver, r = min(every, key=rank)
    return r.with_extra(known_from=f"{solver} seed {r.seed}", truth_kind=BEST_KNOWN)


def certified_truth(case: str, argv: list[str]) -> SolverResult:
    """The ground truth of a ``certified`` case: the optimum of one regular ring of the formation
    family (:func:`uavrl.physics.formations.ring_optimum`: P4 at T_th = 0 s with r and tau searched,
    own channels), evaluated at the training resolution and validated at the report resolution like
    any solver's best (``result.json``'s schema, ``truth_kind`` :data:`CERTIFIED`). ConfigError,
    naming the case, where the closed form does not apply or its design fails at the report resolution."""
    from uavrl.physics import evaluate_designs
    from uavrl.physics.formations import ring_optimum
    from uavrl.problems import BestTracker
    from uavrl.reporting.results import solver_result, validate
    from uavrl.solvers.common import search_setup

    s = search_setup(compose("compare", [*argv, f"case={case}"]))
    phys, problem, names = s.phys, s.problem, list(s.phys.curve.param_names)
    t_th = getattr(problem.config, "t_th", None)
    if (
        phys.curve.name != "formation"
        or phys.curve.per_uav
        or set(phys.space.names) != {"r", "tau"}
        or problem.kind != "min_power_outage_cap"
        or t_th != 0
        or phys.scenario.reuse
    ):
        raise ConfigError(
            f"case {case}: case.truth=certified: allowed for P4 at problem.t_th=0 on curve=formation "
            "with curve.search=[r,tau], no curve.per_uav and own channels (one regular ring, "
            "uavrl.physics.formations.ring_optimum): use case.truth=scan"
        )
    j_r, j_tau = names.index("r"), names.index("tau")
    design = phys.design.clone()
    opt = ring_optimum(
        phys.scenario,
        float(design[0, names.index("turns")]),
        (float(phys.box[0, j_r]), float(phys.box[1, j_r])),
        (float(phys.box[0, j_tau]), float(phys.box[1, j_tau])),
    )
    if opt is None:
        raise ConfigError(
            f"case {case}: case.truth=certified: no ring of {phys.scenario.N} UAVs in curve.box.r covers "
            "the cell: there is no certified optimum (use case.truth=scan)"
        )
    design[0, j_r], design[0, j_tau] = opt.radius_m, opt.tau_s
    tracker = BestTracker(problem)
    ev = evaluate_designs(phys.curve, design, phys.energy, s.spec, phys.device, phys.flight)
    tracker.update(design, problem.score(ev))
    result = solver_result(
        CERTIFIED, "ring_optimum", phys, problem, tracker, validate(phys, problem, tracker.candidates()), s.spec, None
    )
    if not result.feasible:
        raise ConfigError(
            f"case {case}: case.truth=certified: the certified design r={opt.radius_m:.6g} m, "
            f"tau={opt.tau_s:.6g} s is infeasible at the report resolution (outside enforced flight "
            "limits?): use case.truth=scan"
        )
    return result.with_extra(
        truth_kind=CERTIFIED,
        known_from=f"closed form: r = {opt.radius_high_m:.7g} m less 2.5 mm (covering for r in "
        f"[{opt.radius_low_m:.7g}, {opt.radius_high_m:.7g}] m), the speed of least "
        f"power there; infimum {opt.infimum_w:.8g} W",
    )
