"""``python -m uavrl.compare``: the ground truth, every solver on every case, then the report
(:mod:`uavrl.compare.job` is one job, and its docstring the command's help)."""

from __future__ import annotations

import sys
from pathlib import Path


from uavrl.shell import app, orchestrator
from uavrl.core import interrupt
from uavrl.configuration.config import check_sections, compose, settings
from uavrl.core.errors import ConfigError
from uavrl.shell.estimates import announce
from uavrl.shell.orchestrator import Phase
from uavrl.shell.resources import Limits
from uavrl.shell.runs import RunFolder, check_writable_folder
from uavrl.compare.settings import CERTIFIED, CompareConfig, CompareSettings
from uavrl.compare.job import JOB
from uavrl.compare.folder import RECORD, _record, check_record, continue_command, experiment_argv
from uavrl.compare.truth import certified_truth, truth_kind
from uavrl.compare.assemble import assemble, case_physics


# ---- the whole comparison ---------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    """Run the ground truth, then every solver, then assemble; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    folder: list[Path] = []  # compare.dir, once known

    def kept() -> str:
        if not (folder and (folder[0] / RECORD).is_file()):  # no comparison there yet: no job has run
            return "nothing was written"
        return f"finished jobs are kept: continue with: {continue_command(argv)}"

    return app.run_study("uavrl.compare", lambda: _main(argv, folder), kept)


def _main(argv: list[str], folder: list[Path]) -> int:
    validate_only = app.VALIDATE_FLAG in argv
    argv = [a for a in argv if a != app.VALIDATE_FLAG]
    if any(a in ("-h", "--help") or a.split("=")[0] in app.HYDRA_FLAGS for a in argv):
        return app.main(JOB, argv)
    orchestrator.check_own_sweeps("uavrl.compare", argv, "compare", "compare.cases, compare.solvers and compare.seeds")
    cfg = compose("compare", argv)  # case=<name> checked as any group's option
    argv = one_case(argv)
    cfg = compose("compare", argv)
    c = settings(CompareSettings, cfg.compare, "compare")  # first: the root's budget follows compare.budget
    c.check_options(argv)
    root = settings(CompareConfig, cfg, "")
    check_sections("compare", cfg, JOB.sections)
    if not root.only_assemble:
        check_writable_folder(c.dir, "compare.dir")
    out = Path(c.dir)
    folder.append(out)
    c = check_record(out, c, argv, assemble_only=root.only_assemble)
    exp = experiment_argv(out, c, argv, root.only_assemble)
    kinds = {case: truth_kind(case, exp) for case in c.cases}
    # computed before any job runs: a case the closed form does not fit is refused first
    certified = {case: certified_truth(case, exp) for case, kind in kinds.items() if kind == CERTIFIED}
    if not root.only_assemble:
        least = check_total_time(c, argv, settings(Limits, cfg.limits, "limits"))
        phases = comparison_phases(c, argv)
        # every job of both phases, before the first runs
        v = orchestrator.validate(phases, [], estimate=True, here=True, prog="uavrl.compare")
        if v.error is not None:
            print(f"uavrl.compare: error: {v.error.message}", file=sys.stderr)
            return 2
        announce("uavrl.compare", v.jobs, v.expected, max(least, v.seconds))
        if validate_only:
            return 0
        interrupt.pause_point("study-validated")
        import json

        before = json.loads((out / RECORD).read_text()) if (out / RECORD).is_file() else None
        RunFolder(out).write_json(RECORD, _record(c, argv, before))
        for phase in orchestrator.announced(phases, v, "uavrl.compare"):
            code = orchestrator.run_here(phase, [])
            if code > 128:  # interrupted: the finished jobs are kept and the same command continues
                print(
                    f"uavrl.compare: interrupted by signal {code - 128}; finished jobs are kept: continue with: "
                    f"{continue_command(argv)}",
                    file=sys.stderr,
                )
            if code:
                return code
    report = assemble(out, c, case_physics(exp), kinds, certified)
    print(report["headline_markdown"])
    print(f"written: {out / 'COMPARE.md'}, {out / 'compare.json'}", file=sys.stderr)
    return 0


def one_case(argv: list[str]) -> list[str]:
    """``case=<name>`` of the whole comparison: the comparison of that case alone
    (``compare.cases=[<name>]``; the jobs set ``case`` themselves); ConfigError beside ``compare.cases=``."""
    cases = [a for a in argv if a.startswith("case=")]
    if not cases:
        return argv
    listed = [a for a in argv if a.split("=", 1)[0].lstrip("+") == "compare.cases"]
    if listed:
        raise ConfigError(
            f"{cases[-1]} beside {listed[-1]}: a case is the comparison of that one case "
            "(compare.cases=[<name>]): give one of them"
        )
    return [*(a for a in argv if a not in cases), f"compare.cases=[{cases[-1].split('=', 1)[1]}]"]


def comparison_phases(c: CompareSettings, argv: list[str]) -> list[Phase]:
    """The ground truth of every case, then every solver x seed on every case: two sweeps of the
    comparison's jobs (:data:`uavrl.compare.job.ENTRY`) under ``compare.dir``."""
    out, cases = Path(c.dir), f"case={','.join(c.cases)}"
    scanned = [case for case in c.cases if truth_kind(case, argv) == "scan"]
    truth = [
        Phase(
            "truth",
            "compare.job",
            (
                *argv,
                f"case={','.join(scanned)}",
                "solver=scan",
                f"hydra.sweep.dir={out / 'truth'}",
                "hydra.sweep.subdir=${case.name}",
            ),
            "the ground truth of every case",
        )
    ]
    return [
        *(truth if scanned else []),
        Phase(
            "jobs",
            "compare.job",
            (
                *argv,
                cases,
                f"solver={','.join(c.solvers)}",
                f"seed=range({c.seeds})",
                f"hydra.sweep.dir={out / 'jobs'}",
                "hydra.sweep.subdir=${case.name}/${solver.name}/s${seed}",
            ),
            "every solver and seed on every case",
        ),
    ]


def check_total_time(c: CompareSettings, argv: list[str], limits: Limits) -> float:
    """Refuse a comparison whose solver jobs together (cases x solvers x seeds, ``compare.budget``
    evaluations each at the training resolution) take longer than ``limits.hours`` even at the
    optimistic rate of :func:`uavrl.shell.resources.check_time`; returns that lower bound in s. Each job is
    also checked alone when it is validated."""
    from uavrl.envs.env_settings import EnvSettings
    from uavrl.configuration.experiment import build_physics
    from uavrl.solvers.objective import search_spec
    from uavrl.shell.resources import resolution_of

    jobs = len(c.solvers) * c.seeds
    seconds = 0.0
    for case in c.cases:
        cfg = compose("compare", [*argv, f"case={case}"])
        phys = build_physics(cfg)
        res = resolution_of(phys.curve, search_spec(phys, settings(EnvSettings, cfg.env, "env")), phys.energy)
        seconds += jobs * c.budget * res.least_seconds()
    if seconds > limits.hours * 3600:
        fit = max(1, int(c.budget * limits.hours * 3600 / seconds))
        raise ConfigError(
            f"the whole comparison ({jobs * len(c.cases)} solver jobs of compare.budget={c.budget} "
            f"evaluations) takes at least {seconds / 3600:.3g} h on this machine but limits.hours allows "
            f"{limits.hours:g} h: use compare.budget <= {fit} or fewer compare.seeds, cases or solvers"
        )
    return seconds


if __name__ == "__main__":
    sys.exit(main())
