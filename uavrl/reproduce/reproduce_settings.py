"""``reproduce.*``: what the reproduction runs and where (``conf/reproduce/``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uavrl.core.errors import ConfigError, check_choice, check_once
from uavrl.core.settings import Settings, setting


def _strings(key: str, values: Any) -> tuple[str, ...]:
    if isinstance(values, str) or not all(isinstance(v, str) for v in values):
        raise ConfigError(f"{key}={values!r}: allowed a list of override strings such as ['coverage.dt=0.5']")
    return tuple(values)


@dataclass(frozen=True)
class ReproduceSettings(Settings):
    section = "reproduce"

    name: str = setting("default", doc="the preset's name")
    dir: str = setting("runs/reproduce", doc="folder of the jobs and of REPORT.md, report.html, report.json")
    problems: tuple[str, ...] = setting(
        default_factory=lambda: ("P1", "P2", "P3a", "P3b", "P4"),
        doc="problems whose ground truth and TD3 run are reported",
    )
    curves: tuple[str, ...] = setting(
        default_factory=lambda: ("spiral", "oval"),
        doc="families of the paper, front and trade-off phases (any registered "
        "family with parameters of its own, plugins included; the paper phase "
        "runs those the paper reports; the free-form family: phase front_free)",
    )
    t_th: dict[str, tuple[float, ...]] = setting(
        default_factory=lambda: {"spiral": (40.0, 60.0, 100.0, 200.0), "oval": (2.0, 5.0, 20.0)},
        doc="P4 caps (s) of the trade-off sweep per family (TD3 runs; phase sweep_<family>); "
        "the caps of a family not in reproduce.curves are not used",
    )
    physics: tuple[str, ...] = setting(
        default_factory=tuple, doc="overrides for every job (scenario.*, coverage.*, ...)"
    )
    search: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the searching jobs (env.*)")
    train: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the TD3 jobs (train.*, agent.*)")
    scan: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the ground-truth jobs (scan.*)")
    pareto: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the front jobs (pareto.*)")
    phases: tuple[str, ...] = setting(
        default_factory=tuple,
        doc="phases to run (empty: all): audit, paper, truth, "
        "td3, front, front_tau_<family>, front_free, sweep_<family> (sweep_spiral, "
        "sweep_oval), tau_<family> (tau_spiral, tau_oval)",
    )
    free_form: bool = setting(
        True,
        doc="phase front_free: the NSGA-II front of the free-form family (curve=fourier, "
        "tau searched, started at its default ring), drawn in every panel of Fig. 12",
    )
    tau_budget: int = setting(
        1000,
        doc="evaluations of each CMA-ES run of the tau phases (each problem with tau "
        "searched, as eqs. 12 and 15 state)",
        ge=1,
        le=10**9,
        integer=True,
    )

    def check(self) -> None:
        for key in ("physics", "search", "train", "scan", "pareto", "phases"):
            object.__setattr__(self, key, _strings(f"reproduce.{key}", getattr(self, key)))
        for key in ("physics", "search", "train", "scan", "pareto"):
            for o in getattr(self, key):
                if o.split("=", 1)[0].lstrip("+~") in ("resume", "hydra.sweep.dir", "hydra.sweep.subdir"):
                    raise ConfigError(
                        f"reproduce.{key}: {o!r}: the reproduction sets {o.split('=', 1)[0]} on every "
                        "job itself (its jobs resume with resume=auto): leave it out"
                    )
        from uavrl.physics import CURVES

        curves = tuple(self.curves) if not isinstance(self.curves, str) else (self.curves,)
        if not curves:
            raise ConfigError(f"reproduce.curves=[]: allowed a non-empty list of {', '.join(CURVES)}")
        for c in curves:
            check_choice("reproduce.curves", c, CURVES)
        check_once("reproduce.curves", curves)
        free = [c for c in curves if not CURVES[c].own_names]
        if free:  # its dense front would grid every parameter of every UAV
            fits = [c for c in curves if c not in free] or [c for c, cls in CURVES.items() if cls.own_names]
            raise ConfigError(
                f"reproduce.curves={list(curves)}: curve={free[0]} builds its parameters per fleet "
                "(scenario.N), and the front phase grids a family's own few (its NSGA-II front is "
                f"phase front_free, reproduce.free_form=true): use reproduce.curves=[{','.join(fits)}]"
            )
        object.__setattr__(self, "curves", curves)
        caps: dict[str, tuple[float, ...]] = {}
        for curve, values in dict(self.t_th).items():
            check_choice(f"reproduce.t_th.{curve}: the family", curve, CURVES)
            if curve not in curves:  # the caps of a family this reproduction leaves out
                continue
            try:
                vals = tuple(float(v) for v in values)
            except (TypeError, ValueError):
                raise ConfigError(f"reproduce.t_th.{curve}={values!r}: allowed a list of caps >= 0 (s)") from None
            if any(not v >= 0 for v in vals):
                raise ConfigError(f"reproduce.t_th.{curve}={list(vals)}: allowed caps >= 0 (s)")
            check_once(f"reproduce.t_th.{curve}", (f"{v:g}" for v in vals))  # as its jobs (and folders) are named
            caps[curve] = vals
        object.__setattr__(self, "t_th", caps)
        known = (
            "audit",
            "paper",
            "truth",
            "td3",
            "front",
            *self.front_tau_phases(),
            *(("front_free",) if self.free_form else ()),
            *self.sweep_phases(),
            *self.tau_phases(),
        )
        for ph in self.phases:
            if ph not in known:
                raise ConfigError(f"reproduce.phases: {ph!r} is not a phase: allowed {', '.join(known)}")
        probs = tuple(getattr(self, "problems"))
        if not probs:
            raise ConfigError("reproduce.problems=[]: allowed a non-empty list of P1, P2, P3a, P3b, P4")
        check_once("reproduce.problems", probs)
        object.__setattr__(self, "problems", probs)

    def problem_families(self) -> dict[str, tuple[str, ...]]:
        """Family -> the problems of ``reproduce.problems`` posed on it (each problem's config names
        its family), in order."""
        from uavrl.configuration.config import compose

        out: dict[str, list[str]] = {}
        for p in self.problems:
            out.setdefault(str(compose("optimize", [f"problem={p}"]).curve.name), []).append(p)
        return {c: tuple(ps) for c, ps in out.items()}

    def tau_phases(self) -> tuple[str, ...]:
        """The phases with tau searched: ``tau_<family>`` for each family of the problems."""
        return tuple(f"tau_{c}" for c in self.problem_families())

    def front_tau_phases(self) -> tuple[str, ...]:
        """The fronts with tau searched: ``front_tau_<family>`` for each family of ``reproduce.curves``."""
        return tuple(f"front_tau_{c}" for c in self.curves)

    def sweep_phases(self) -> tuple[str, ...]:
        """The trade-off phases: ``sweep_<family>`` for each family with caps in ``reproduce.t_th``."""
        return tuple(f"sweep_{c}" for c, caps in self.t_th.items() if caps)

    def paper_curves(self) -> tuple[str, ...]:
        """The families of ``reproduce.curves`` that the paper's tables report designs of."""
        from uavrl.reporting.paper_tables import paper_rows

        reported = {r.curve for r in paper_rows()}
        return tuple(c for c in self.curves if c in reported)


@dataclass(frozen=True)
class ReproduceConfig(Settings):
    """``conf/reproduce.yaml``."""

    reproduce: Any = None
    only_assemble: bool = setting(False, doc="assemble the report from reproduce.dir without running jobs")
