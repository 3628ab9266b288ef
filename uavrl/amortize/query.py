"""Answer one planning question with a trained policy:
``python -m uavrl.amortize query policy=RUN N=7 gamma_db=2 rho=3000 H=120 t_th=0 [refine=100]``.

The zero-shot design is one forward pass of the actor (its time is reported apart from the start-up and
the validation); ``refine=K`` adds a CMA-ES of K evaluations at the training resolution warm-started
there. Both are validated at the report resolution of the training run (``coverage.*``) in the query's
scenario. A scenario outside the trained distribution is refused in one line (``extrapolate=true``
answers it anyway, and says which quantities are outside). Writes ``result.json`` into the run folder and
prints the design, its power and worst T_max, and the ``python -m uavrl.evaluate`` command that scores it again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from uavrl.amortize.context import KEYS, describe
from uavrl.configuration.config import settings
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import RootConfig, seed_setting
from uavrl.shell.runs import RunFolder
from uavrl.core.settings import setting


def refine_setting(default: int) -> Any:
    return setting(
        default,
        doc="CMA-ES evaluations warm-started at the policy's design (0: zero-shot only)",
        ge=0,
        le=10**7,
        integer=True,
    )


def refine_sigma_setting() -> Any:
    return setting(0.03, doc="the refinement's initial CMA-ES step, a fraction of the box", gt=0.0, le=1.0)


@dataclass(frozen=True)
class QueryConfig(RootConfig):
    """``conf/amortize_query.yaml``."""

    policy: str | None = setting(None, optional=True, doc="a run folder of python -m uavrl.amortize (or its policy.pt)")
    N: int = setting(5, doc="number of UAVs", ge=1, le=10_000, integer=True)
    gamma_db: float = setting(0.1, doc="SNR threshold", unit="dB", ge=-300.0, le=300.0)
    rho: float = setting(4000.0, doc="cell radius", unit="m", ge=1.0, le=1e7)
    H: float = setting(100.0, doc="UAV altitude", unit="m", ge=0.0, le=1e5)
    t_th: float = setting(0.0, doc="cap on every point's T_max", unit="s", ge=0.0, le=1e6)
    refine: int = refine_setting(0)
    extrapolate: bool = setting(False, doc="answer a scenario outside the trained distribution (with a warning)")
    refine_sigma: float = refine_sigma_setting()
    seed: int = seed_setting()
    limits: Any = None


@dataclass
class Job:
    policy: Any
    ctx: Any
    outside: list[str]
    refine: int
    seed: int
    sigma: float


def check_fits(policy: Any, ctx: Any, cfg: DictConfig) -> None:
    """One design of the query's scenario must fit in memory at the report resolution (an extrapolated N or
    cell can be far larger than the trained ones)."""
    from uavrl.physics.coverage import resolve_backend
    from uavrl.shell.resources import Limits
    from uavrl.solvers.common import check_report_resolution

    limits = settings(Limits, cfg.limits, "limits")
    phys = policy.physics(ctx)
    try:
        check_report_resolution(phys, limits, resolve_backend(phys.coverage.backend, phys.device, phys.scenario.N))
    except ConfigError as e:  # the report resolution is the policy's: the remedy is the scenario or the limit
        why = str(e).split(": use ")[0]
        raise ConfigError(
            f"{describe(ctx)}: {why} (the policy's report resolution): allowed a smaller scenario, or "
            "a larger limits.memory_gib"
        ) from None


def prepare(cfg: DictConfig) -> Job:
    from uavrl.amortize.train import policy_path

    c = settings(QueryConfig, cfg, "")
    policy_path(c.policy)  # a missing policy is refused before torch is imported

    from uavrl.amortize.policy import Policy, context_tensor, load_policy

    policy = Policy(load_policy(c.policy))
    ctx = context_tensor({k: getattr(c, k) for k in KEYS})
    outside = policy.check_context(ctx, c.extrapolate)
    check_fits(policy, ctx, cfg)
    return Job(policy, ctx, outside, c.refine, c.seed, c.refine_sigma)


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    import sys

    p = job.policy
    ctx = job.ctx
    if job.outside:
        print(f"uavrl.amortize query: warning: extrapolating: {'; '.join(job.outside)}", file=sys.stderr)
    phys = p.physics(ctx)
    zero = p.answer(ctx, phys)
    designs = [zero.params]
    refined = None
    if job.refine:
        found = p.search(ctx, job.refine, job.seed, start=zero.params, phys=phys, sigma=job.sigma)
        refined = found.answer
        designs += [list(c.params) for c in found.candidates if list(c.params) != zero.params]
    records = p.validate(ctx, designs, phys)
    out: dict[str, Any] = {
        "kind": "amortized_query",
        "context": {k: float(ctx[j]) for j, k in enumerate(KEYS)},
        "family": p.family,
        "outside": job.outside,
        "zero_shot": {
            **records[0],
            "forward_ms": round(1e3 * zero.seconds, 3),
            "evaluate": p.evaluate_command(ctx, records[0]["params"]),
        },
    }
    best = records[0]
    if refined is not None:
        best = p.best_of(records)
        out["refined"] = {
            **best,
            "evaluations": refined.evaluations,
            "search_s": round(refined.seconds, 3),
            "evaluate": p.evaluate_command(ctx, best["params"]),
        }
    folder.write_json("result.json", out)
    which = "refined" if refined is not None else "zero-shot"
    design = ", ".join(f"{k}={v:.6g}" for k, v in best["params"].items())
    verdict = "feasible" if best["feasible"] else f"over the cap T_th={float(ctx[4]):g} s"
    print(
        f"{describe(ctx)}: {which} {p.family} {design}: {best['avg_power_w']:.3f} W, worst T_max "
        f"{best['tmax_worst_s']:.4g} s ({verdict}; forward pass {1e3 * zero.seconds:.2f} ms); "
        f"{folder.file('result.json')}"
    )
    print(f"  score it again: {out[which.replace('-', '_')]['evaluate']}")
    return 0
