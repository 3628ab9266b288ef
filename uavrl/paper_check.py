"""The convention audit: ``python -m uavrl.paper_check [coverage.grid_n=101] [coverage.dt=0.1]``.

Every design the paper reports (Tables 2-5, ``uavrl/data/paper_tables.csv``), its average power
under each energy method and power step (``energy_dts``) and its worst T_max under each trajectory
convention and coverage window (``windows``) at the report resolution (``coverage.*``), next to the
paper's numbers; which reading comes closest, and the inconsistencies the numbers reveal
(:mod:`uavrl.reporting.audit`). Writes ``audit.json`` and ``AUDIT.md`` into its run folder (default
``runs/paper_check/<time>``) and prints the Markdown.
"""

from __future__ import annotations

import sys
import dataclasses
from dataclasses import dataclass

from omegaconf import DictConfig

from uavrl.shell import app
from uavrl.reporting.audit import audit, findings, markdown
from uavrl.configuration.config import settings
from uavrl.core.errors import ConfigError, check_choice
from uavrl.configuration.experiment import PhysicsConfig
from uavrl.physics import CoverageSpec, Scenario
from uavrl.physics.coverage import WINDOWS
from uavrl.reporting.paper_tables import paper_rows
from uavrl.shell.resources import RUN_FILES_BYTES, Limits, Outputs, check_evaluation, resolution_of
from uavrl.shell.runs import RunFolder
from uavrl.core.settings import setting


@dataclass(frozen=True)
class PaperCheckConfig(PhysicsConfig):
    """``conf/paper_check.yaml``: its own keys (the groups are validated by their own classes)."""

    energy_dts: tuple[float, ...] = setting(
        default_factory=lambda: (0.1, 1.0, 4.0, 10.0), doc="power sample steps to try (s)"
    )
    windows: tuple[str, ...] = setting(default_factory=lambda: ("horizon", "steady"), doc="coverage windows to try")

    def check(self) -> None:
        dts = tuple(self.energy_dts)
        if not dts or any(not isinstance(d, (int, float)) or not d > 0 for d in dts):
            raise ConfigError(f"energy_dts={list(dts)}: allowed a non-empty list of steps > 0 (s)")
        object.__setattr__(self, "energy_dts", tuple(float(d) for d in dts))
        ws = tuple(check_choice("windows", w, WINDOWS) for w in self.windows)
        if not ws:
            raise ConfigError("windows=[]: allowed a non-empty list of horizon, steady")
        object.__setattr__(self, "windows", ws)


@dataclass
class Job:
    root: PaperCheckConfig
    scenario: Scenario
    spec: CoverageSpec
    limits: Limits | None = None


def prepare(cfg: DictConfig) -> Job:
    from uavrl.physics import make_curve
    from uavrl.physics.coverage import check_resolution

    root = settings(PaperCheckConfig, cfg, "")
    scenario = settings(Scenario, cfg.scenario, "scenario")
    spec = settings(CoverageSpec, cfg.coverage, "coverage")
    limits = settings(Limits, cfg.limits, "limits")
    from uavrl.physics import EnergySpec

    energy = settings(EnergySpec, cfg.energy, "energy")
    for name in dict.fromkeys(r.curve for r in paper_rows()):  # the families the paper reports
        curve = make_curve(name, scenario)
        for w in root.windows:
            check_resolution(curve, dataclasses.replace(spec, window=w))
        res = resolution_of(curve, spec, energy)
        check_evaluation(res, limits, spec.backend, {"coverage.dt": spec.dt, "coverage.grid_n": spec.grid_n})
        for method in curve.energy_methods:  # the audit samples every method at every step of energy_dts
            for dt in root.energy_dts:
                if dt <= float(curve.energy_span(method, curve.default_design()).min()):
                    check_evaluation(
                        resolution_of(curve, spec, EnergySpec(method, dt)),
                        limits,
                        spec.backend,
                        {"energy.dt": dt},
                        what=f"the power reading {method} of {name}",
                        names={"energy.dt": "every step of energy_dts"},
                    )
    return Job(root, scenario, spec, limits)


READING_BYTES = 1024
"""One reading of one paper row (a power or coverage number with its conventions) in audit.json and
AUDIT.md together, with slack."""


def outputs(job: Job) -> Outputs:
    """audit.json and AUDIT.md: every reading (power at each step of energy_dts under each method and
    schedule, coverage under each window) of every paper row, and the run's files."""
    readings = 4 * len(job.root.energy_dts) + len(job.root.windows) + 8
    return Outputs(
        len(paper_rows()) * readings * READING_BYTES + RUN_FILES_BYTES,
        job.limits,
        f"the audit of {len(paper_rows())} paper rows",
        "use fewer energy_dts or windows",
    )


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    rows = audit(job.scenario, job.spec, list(job.root.energy_dts), list(job.root.windows))
    found = findings(rows, job.scenario)
    folder.write_json(
        "audit.json", {"rows": rows, "findings": found, "resolution": {"grid_n": job.spec.grid_n, "dt_s": job.spec.dt}}
    )
    md = markdown(rows, found, job.spec)
    folder.write_text("AUDIT.md", md)
    print(md)
    return 0


ENTRY = app.Entry(
    "paper_check", prepare, run, may_change=("limits",), doc=__doc__, outputs=("audit.json", "AUDIT.md"), writes=outputs
)


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.paper_check import main as _main

    sys.exit(_main())
