"""Every refusal that suggests an override suggests one its own entry point takes.

Each row of :data:`REFUSALS` is a bad command line (an entry point and its overrides, the last one
the bad one) and the key its one-line message must suggest. The test runs the command in process
(``--validate-only`` where validation sees the fault), reads the suggested ``key=value`` (or
``key >= value`` / ``key <= value``) after a ``use`` in the message, puts it in place of the bad
override (and of any override of the same key), runs again and checks that the command now
passes, or fails for another reason. A new refusal that suggests a fix is one more row.
"""

from __future__ import annotations

import importlib
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

PLAN = [
    "plan=quick",
    "plan.dir={tmp}/plan",
    "plan.uavs=[2]",
    "plan.requirements=[0.1]",
    "plan.channels=[0]",
    "plan.families=[oval]",
    "plan.caps=[0]",
]
"""One cell of one family: a fast plan to validate."""


def reproduce(phase: str = "sweep_spiral") -> list[str]:
    """The quick reproduction's one phase (by default its one TD3 job of the spiral's trade-off sweep):
    a fast reproduction to validate."""
    return ["reproduce=quick", "reproduce.dir={tmp}/rep", "reproduce.problems=[P4]", f"reproduce.phases=[{phase}]"]


EVALUATE = ["coverage.grid_n=11", "coverage.dt=5", "max_plots=0"]


def linked_empty_folder(tmp: Path) -> None:
    """``{tmp}/link``: a symbolic link to the empty folder ``{tmp}/real``."""
    (tmp / "real").mkdir()
    (tmp / "link").symlink_to(tmp / "real")


@dataclass(frozen=True)
class Refusal:
    entry: str  # the module whose main() the command runs
    argv: tuple[str, ...]  # the command line; its last override is the bad one ({tmp}: the test's folder)
    key: str  # the key the message's fix sets
    validate_only: bool = True  # False: validation cannot see the fault (a run folder), so it runs
    setup: Callable[[Path], None] | None = None

    def __str__(self) -> str:
        return f"{self.entry}:{self.argv[-1]}"


REFUSALS = [
    # the plan sets the cells' keys (issue 33: "choose families with plan.families")
    Refusal("uavrl.plan.__main__", (*PLAN, "cell.N=3"), "plan.uavs"),
    Refusal("uavrl.plan.__main__", (*PLAN, "cell.channels=2"), "plan.channels"),
    Refusal("uavrl.plan.__main__", (*PLAN, "cell.N=2,3"), "plan.uavs"),
    Refusal("uavrl.plan.__main__", (*PLAN, "cell.assignment=proximity"), "plan.assignments"),
    Refusal("uavrl.plan.__main__", (*PLAN, "cell.mode=rate"), "plan.requirement"),
    Refusal("uavrl.plan.__main__", (*PLAN, "scenario.N=3"), "plan.uavs"),
    Refusal("uavrl.plan.__main__", (*PLAN, "scenario.H=200"), "plan.H"),
    Refusal("uavrl.plan.__main__", (*PLAN, "scenario.channels=[0,0]"), "plan.channels"),
    Refusal("uavrl.plan.__main__", (*PLAN, "curve=spiral"), "plan.families"),
    Refusal("uavrl.plan.__main__", (*PLAN, "curve.search=[a,b]"), "plan.search_tau"),
    # a searched tau's box top sizes the power samples (issue 33: reported as curve.tau)
    Refusal("uavrl.plan.__main__", (*PLAN, "curve.box.tau=[100,1e9]"), "curve.box.tau"),
    Refusal("uavrl.frontier", ("curve.search=[k,zeta,tau]", "curve.box.tau=[100,1e9]"), "curve.box.tau"),
    Refusal("uavrl.optimize", ("curve.search=[k,zeta,tau]", "budget=4", "curve.box.tau=[100,1e9]"), "curve.box.tau"),
    # the plan's fronts are computed at env.* (the message named coverage.*)
    Refusal("uavrl.plan.__main__", (*PLAN, "env.grid_n=40001"), "env.grid_n"),
    # the reproduction's own keys (issue 33: pareto.method=nsga2, hydra.sweep.subdir)
    Refusal("uavrl.reproduce.__main__", (*reproduce(), "reproduce.curves=[spiral,fourier]"), "reproduce.curves"),
    Refusal("uavrl.reproduce.__main__", (*reproduce(), "reproduce.t_th.spiral=[5,5]"), "reproduce.t_th.spiral"),
    Refusal("uavrl.reproduce.__main__", (*reproduce(), "reproduce.problems=[P4,P4]"), "reproduce.problems"),
    # a job's key the reproduction gives its jobs through its lists (the message named the job's key)
    Refusal(
        "uavrl.reproduce.__main__",
        (*reproduce("audit"), "reproduce.physics=['limits.memory_gib=0.5','coverage.grid_n=20000']"),
        "reproduce.physics",
    ),
    Refusal(
        "uavrl.reproduce.__main__",
        (*reproduce("front"), "reproduce.pareto=['limits.memory_gib=0.5','pareto.n=100000']"),
        "reproduce.pareto",
    ),
    Refusal(
        "uavrl.reproduce.__main__",
        (*reproduce(), "reproduce.search=['limits.memory_gib=0.5','env.grid_n=50001']"),
        "reproduce.search",
    ),
    Refusal(
        "uavrl.reproduce.__main__",
        (*reproduce(), "reproduce.train=['train=quick','agent.batch_size=100000']"),
        "reproduce.train",
    ),
    # the entry points' own resource refusals
    Refusal("uavrl.evaluate", ("limits.memory_gib=0.5", "coverage.grid_n=20000"), "coverage.grid_n"),
    Refusal("uavrl.scan", ("scan.n=100000",), "scan.n"),
    Refusal("uavrl.train", ("agent.batch_size=1000000",), "agent.batch_size"),
    # a list naming a value twice
    Refusal("uavrl.plan.__main__", (*PLAN, "plan.uavs=[2,2]"), "plan.uavs"),
    Refusal("uavrl.plan.__main__", (*PLAN, "plan.families=[oval,oval]"), "plan.families"),
    Refusal(
        "uavrl.compare.__main__",
        (
            "compare=quick",
            "compare.dir={tmp}/cmp",
            "compare.solvers=[random]",
            "compare.seeds=1",
            "compare.cases=[P1,P1]",
        ),
        "compare.cases",
    ),
    # a disk limit below what a run writes (the plan's hint named env.dt, which cannot help a 1e-9 GiB limit)
    Refusal("uavrl.plan.__main__", (*PLAN, "limits.disk_gib=1e-9"), "limits.disk_gib"),
    Refusal("uavrl.evaluate", (*EVALUATE, "limits.disk_gib=1e-9"), "limits.disk_gib"),
    # a run folder that is a link to an empty folder (issue 33: "not empty ... resume=")
    Refusal(
        "uavrl.evaluate",
        (*EVALUATE, "hydra.run.dir={tmp}/link"),
        "hydra.run.dir",
        validate_only=False,
        setup=linked_empty_folder,
    ),
]

SUGGESTION = re.compile(r"\b(?:use|or) ([A-Za-z_][\w.]*)(=| >= | <= )(\[[^\]]*\]|[^\s,;()]+)")
"""A fix a message suggests: ``use key=value``, ``use key >= value`` or ``use key <= value`` (or, of an
alternative: ``..., or key=value``)."""


def suggested(line: str, key: str) -> str:
    """The override ``key=value`` that ``line`` suggests for ``key`` (a bound as its value)."""
    fixes = {k: v for k, _, v in SUGGESTION.findall(line)}
    assert key in fixes, f"no 'use {key}=...' in: {line}"
    return f"{key}={fixes[key]}"


def refusal_line(entry: str, argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """Run ``entry``'s main on ``argv`` in this process: its exit status and its stderr's last line."""
    code = importlib.import_module(entry).main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return code, err[-1] if err else ""


@pytest.mark.parametrize("case", REFUSALS, ids=str)
def test_a_printed_fix_is_one_the_entry_point_takes(case: Refusal, tmp_path, capsys, monkeypatch):
    """The bad command is refused (exit 2, one line); with the fix its line suggests, it passes or is
    refused for another reason (not again with the same fix)."""
    monkeypatch.chdir(tmp_path)
    if case.setup is not None:
        case.setup(tmp_path)
    flag = ["--validate-only"] if case.validate_only else []
    argv = [a.format(tmp=tmp_path) for a in case.argv]
    code, line = refusal_line(case.entry, [*argv, *flag], capsys)
    assert code == 2 and ": error: " in line, (code, line)
    fix = suggested(line, case.key)
    fixed = [a for a in argv[:-1] if a.split("=", 1)[0] != case.key] + [fix]
    again, after = refusal_line(case.entry, [*fixed, *flag], capsys)
    assert again == 0 or (again == 2 and after != line and fix not in after), (fix, after)


def test_a_designs_files_own_tau_is_named_as_the_file_not_curve_tau(tmp_path, capsys, monkeypatch):
    """A designs CSV with a tau column sets the longest period: curve.tau would change nothing."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.csv").write_text("k,zeta,tau\n0.77,13.4,1e9\n")
    code, line = refusal_line("uavrl.evaluate", [f"designs={tmp_path / 'd.csv'}", "--validate-only"], capsys)
    assert code == 2 and f"or the tau of designs={tmp_path / 'd.csv'} <= " in line and "curve.tau" not in line, line
    (tmp_path / "e.csv").write_text("k,zeta\n0.77,13.4\n")  # no tau column: every design at curve.tau
    code, line = refusal_line(
        "uavrl.evaluate", [f"designs={tmp_path / 'e.csv'}", "curve.tau=1e9", "--validate-only"], capsys
    )
    assert code == 2 and "or curve.tau <= " in line, line


@pytest.mark.parametrize("content", [None, "notes.txt"])
def test_a_run_folder_named_by_a_link_is_refused_as_a_link(tmp_path, content):
    """A link to an empty folder names that folder; a link to one holding files, what to do; neither
    is "a folder that is not empty" with a resume= hint (the link itself is what a run refuses)."""
    from uavrl.core.errors import ConfigError
    from uavrl.shell.runs import RunFolder

    (tmp_path / "real").mkdir()
    if content:
        (tmp_path / "real" / content).write_text("mine")
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with pytest.raises(ConfigError) as e:
        RunFolder.create(tmp_path / "link", key="hydra.run.dir", config_yaml="", info={}, unique=False)
    line = str(e.value)
    assert "is a symbolic link to" in line and "not empty" not in line and "resume=" not in line, line
    assert (f"use hydra.run.dir={os.path.realpath(tmp_path / 'real')}" in line) == (content is None), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]
