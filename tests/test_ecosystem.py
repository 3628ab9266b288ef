"""What users of Hydra, wandb, TensorBoard and pip expect: several loggers at once
(``logger=[csv,wandb]``, ``logger=[csv,tensorboard]``), ``case=`` (an experiment preset) for every
entry point that solves or judges a problem and one line from every other, and the optional parts (wandb,
tensorboard, optuna, pymoo, the launchers) as extras that a command names when they are missing."""

from __future__ import annotations

import json
import os
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import entry_process

from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "WANDB_MODE": "disabled", "PYTHONPATH": str(ROOT)}


def run(module: str, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``python -m <module> argv`` (an entry point ``uavrl.<entry>``) as a process of its own."""
    assert module.startswith("uavrl."), module
    return entry_process(module.removeprefix("uavrl."), *argv, cwd=cwd, env=ENV, timeout=300)


# ---- several loggers -------------------------------------------------------------------------------
class FakeLogger:
    def __init__(self, kind: str, made: list, **kw) -> None:
        self.kind, self.kw, self.rows = kind, kw, []
        made.append(self)

    def log_metrics(self, metrics, step=None):
        self.rows.append((step, dict(metrics)))


@pytest.fixture
def made(monkeypatch):
    import torchrl.record.loggers as tl

    out: list = []
    monkeypatch.setattr(tl, "get_logger", lambda kind, **kw: FakeLogger(kind, out, **kw))
    return out


def test_a_list_of_loggers_composes_each_under_its_name():
    from uavrl.shell.loggers import LoggerConfig, WandbConfig, chosen

    cfg = compose("train", ["logger=[csv,wandb]", "logger.wandb.project=p", "logger.wandb.tags=[a]"])
    assert list(cfg.logger) == ["csv", "wandb"]
    got = chosen(cfg.logger)
    assert list(got) == ["csv", "wandb"] and type(got["csv"]) is LoggerConfig
    assert got["wandb"].project == "p" and list(got["wandb"].tags) == ["a"] and type(got["wandb"]) is WandbConfig
    assert list(chosen(compose("train", []).logger)) == ["csv"]  # the default
    assert list(chosen(compose("train", ["logger=none"]).logger)) == ["none"]


def test_csv_beside_wandb_writes_the_csv_metrics_once(made, tmp_path):
    """logger=[csv,wandb]: one csv logger (not a second one inside wandb's), one wandb run; every
    row reaches both. logger=wandb alone keeps its CSV (logger.wandb.csv); logger=none logs nothing."""
    from uavrl.shell.loggers import Fanout, RunMeta, chosen, make_loggers

    meta = RunMeta({}, "P4", "oval", "td3", 1, case="P4_oval")
    lg = make_loggers(chosen(compose("train", ["logger=[csv,wandb]"]).logger), tmp_path, meta)
    assert isinstance(lg, Fanout) and [m.kind for m in made] == ["csv", "wandb"]
    lg.log_metrics({"x": 2.0}, step=3)
    assert made[0].rows == made[1].rows == [(3, {"x": 2.0})]
    # the case is the experiment: the group and the first tag
    assert made[1].kw["wandb_kwargs"]["group"] == "P4_oval_td3"
    assert made[1].kw["wandb_kwargs"]["tags"][:2] == ["P4_oval", "P4"]
    made.clear()
    make_loggers(chosen(compose("train", ["logger=wandb"]).logger), tmp_path, meta)
    assert sorted(m.kind for m in made) == ["csv", "wandb"]
    made.clear()
    assert make_loggers(chosen(compose("train", ["logger=none"]).logger), tmp_path, meta) is None and not made
    assert make_loggers(chosen(compose("train", ["logger=csv"]).logger), tmp_path, meta) is made[0]


def test_a_run_folder_from_before_logger_lists_still_reads():
    """config.yaml of an older run: logger.name and its keys beside it (what resume= reads back)."""
    from omegaconf import OmegaConf

    from uavrl.shell.loggers import WandbConfig, chosen

    got = chosen(
        OmegaConf.create(
            {"name": "wandb", "project": "old", "mode": "offline", "group": None, "tags": [], "csv": False}
        )
    )
    assert list(got) == ["wandb"] and got["wandb"].project == "old" and got["wandb"].csv is False
    assert type(got["wandb"]) is WandbConfig and list(chosen(OmegaConf.create({"name": "csv"}))) == ["csv"]


def test_none_beside_another_logger_is_one_line():
    from uavrl.shell.loggers import chosen

    with pytest.raises(ConfigError) as e:
        chosen(compose("train", ["logger=[csv,none]"]).logger)
    assert str(e.value) == (
        "logger=[csv,none]: none selects no logger and cannot be listed with others: use logger=none or logger=[csv]"
    )


def test_an_unknown_logger_in_a_list_is_refused_before_anything_is_written(tmp_path):
    p = run("uavrl.train", ["logger=[csv,nope]", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip() == "uavrl.train: error: unknown option logger=nope: allowed csv, none, tensorboard, wandb"
    assert not list(tmp_path.iterdir())


def test_a_training_with_two_loggers_writes_its_metrics_once(tmp_path):
    """A real (tiny) training with logger=[csv,wandb] and wandb disabled: no network, each CSV row once."""
    from test_train import TINY

    args = [a for a in TINY if not a.startswith("logger=")]
    p = run("uavrl.train", [*args, "logger=[csv,wandb]", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = (tmp_path / "run" / "metrics" / "scalars" / "train" / "reward.csv").read_text().split()
    steps = [float(r.split(",")[0]) for r in rows]
    assert steps and len(steps) == len(set(steps)), rows


def scalars_of(events: Path) -> dict[str, list[tuple[int, float]]]:
    """The scalars of a TensorBoard event folder, read back with TensorBoard's own reader (which
    applies the purge marks a resume writes): tag -> [(step, value)]."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(events), size_guidance={"scalars": 0, "tensors": 0})
    ea.Reload()
    return {t: [(e.step, e.value) for e in ea.Scalars(t)] for t in ea.Tags()["scalars"]}


def test_a_training_with_csv_and_tensorboard_logs_the_same_scalars(tmp_path):
    """logger=[csv,tensorboard]: the event file holds every CSV metric (tag = its path under
    metrics/scalars) at the same steps, each value the CSV's rounded to float32 (what an event
    stores); the run and its resolved config as text."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from test_train import TINY

    args = [a for a in TINY if not a.startswith("logger=")]
    p = run(
        "uavrl.train",
        [*args, "case=P4_oval", "logger=[csv,tensorboard]", "figures=false", f"hydra.run.dir={tmp_path / 'run'}"],
        tmp_path,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    root = tmp_path / "run" / "metrics" / "scalars"
    csv = {
        f.relative_to(root).with_suffix("").as_posix(): [tuple(map(float, r.split(","))) for r in f.read_text().split()]
        for f in root.rglob("*.csv")
    }
    events = tmp_path / "run" / "tensorboard"
    got = scalars_of(events)
    assert "train/reward" in csv and sorted(got) == sorted(csv)
    for tag, rows in csv.items():
        assert [s for s, _ in got[tag]] == [int(s) for s, _ in rows], tag
        assert [v for _, v in got[tag]] == [float(np.float32(v)) for _, v in rows], tag
    ea = EventAccumulator(str(events), size_guidance={"tensors": 0})
    ea.Reload()
    text = {t.split("/")[0]: ea.Tensors(t)[0].tensor_proto.string_val[0].decode() for t in ea.Tags()["tensors"]}
    assert "experiment `P4_oval_td3`" in text["run"] and "`P4_oval`, `P4`, `oval`, `td3`, `seed0`" in text["run"]
    assert "    problem:" in text["config"] and "      t_th: 5.0" in text["config"]


def test_a_resumed_run_hides_the_events_after_its_checkpoint(tmp_path):
    """Resuming from the checkpoint at step 128 (truncate_csv_logs, which drops the CSV rows after it):
    the events logged after it (step 192) are hidden, and the resumed run's own step 192 is the one read."""
    pytest.importorskip("tensorboard")
    from uavrl.shell.loggers import LoggerConfig, TensorboardLogger, truncate_csv_logs

    first = TensorboardLogger.make(LoggerConfig(), tmp_path)
    for step in (64, 128, 192):
        first.log_metrics({"train/reward": float(step)}, step=step)
    truncate_csv_logs(tmp_path, 128)
    TensorboardLogger.make(LoggerConfig(), tmp_path).log_metrics({"train/reward": -1.0}, step=192)
    assert scalars_of(tmp_path / "tensorboard") == {"train/reward": [(64, 64.0), (128, 128.0), (192, -1.0)]}


# ---- case= -----------------------------------------------------------------------------------------
def cfg_job(module: str, argv: list[str], cwd: Path) -> dict:
    p = run(module, [*argv, "--cfg", "job"], cwd)
    assert p.returncode == 0, p.stderr[-2000:]
    return yaml.safe_load(p.stdout)


def test_a_case_sets_its_overrides_in_train_and_optimize(tmp_path):
    """case=P4_oval (conf/case/P4_oval.yaml: P4 on ovals, T_th = 5 s) in uavrl.train and
    uavrl.optimize as in the comparison; the command line still wins over the case."""
    for module in ("uavrl.train", "uavrl.optimize"):
        cfg = cfg_job(module, ["case=P4_oval"], tmp_path)
        assert cfg["case"]["name"] == "P4_oval" and cfg["problem"]["name"] == "P4"
        assert cfg["curve"]["name"] == "oval" and cfg["problem"]["t_th"] == 5.0
    cfg = cfg_job("uavrl.train", ["case=P4_oval", "problem.t_th=7"], tmp_path)
    assert cfg["problem"]["t_th"] == 7.0
    assert cfg_job("uavrl.train", [], tmp_path)["case"] is None
    assert not list(tmp_path.iterdir())


def test_a_case_validates_in_scan():
    """--validate-only of uavrl.scan with a case: its physics (N = 3 fourier curves) is the one composed."""
    cfg = compose("scan", ["case=P3a_fourier_N3"])
    assert cfg.scenario.N == 3 and cfg.curve.name == "fourier" and cfg.case.truth == "best_known"
    from uavrl.scan import ENTRY
    from uavrl.shell.app import main

    assert (
        main(
            ENTRY,
            [
                "case=P3b",
                "scan.n=5",
                "coverage.grid_n=11",
                "coverage.dt=10",
                "env.grid_n=11",
                "env.dt=10",
                "--validate-only",
            ],
        )
        == 0
    )


TAKES = (
    "the entry points that take a case: uavrl.compare, uavrl.evaluate, uavrl.frontier, uavrl.optimize, "
    "uavrl.scan, uavrl.train"
)
CASES = sorted(f.stem for f in (ROOT / "conf" / "case").glob("*.yaml"))


@pytest.mark.parametrize(
    "module,why",
    [
        ("uavrl.plan", "poses none: it plans every family over a grid of cells (pick a preset with plan=)"),
        ("uavrl.reproduce", "sets the problem and family of each of its jobs"),
        ("uavrl.paper_check", "poses none: it audits every row of the paper's tables"),
        ("uavrl.bench", "poses none: it times fixed settings of the evaluator and the update step"),
    ],
)
def test_a_case_where_there_is_none_is_one_line_saying_why(tmp_path, module, why):
    """Every entry point without a problem refuses case= with one line: why, and where a case goes."""
    p = run(module, ["case=P1"], tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    line = p.stderr.strip()
    assert line.startswith(
        f"{module}: error: case=P1: a case (conf/case/) is one problem on one family, and python -m {module} {why}"
    ), line
    assert TAKES in line, line
    assert not list(tmp_path.iterdir())


# P4_oval (T_th = 5 s) on four ovals at an 11^2 grid, dt 10 s: the default (Table 3's Oval 2) covers the
# cell throughout; the three others leave holes for the whole horizon (worst T_max 1000 s), two of them
# cheaper than the default: a verdict that forgets the cap, or scores another problem, ranks one first.
P4_DESIGNS = "a,b\n2510,4000\n0,200\n3500,4000\n4000,4000\n"
COARSE = ["coverage.grid_n=11", "coverage.dt=10"]


def own_scores(argv: list[str], params: list[list[float]]) -> dict:
    """P4's scores of ``params`` as the problem itself gives them (the registry's class, T_th from
    conf/case/P4_oval.yaml), on the physics ``argv`` composes for uavrl.evaluate."""
    import torch

    from uavrl.configuration.experiment import build_physics
    from uavrl.physics import evaluate_designs
    from uavrl.problems import PROBLEMS, OutageCapConfig

    case = yaml.safe_load((ROOT / "conf" / "case" / "P4_oval.yaml").read_text())
    problem = PROBLEMS["min_power_outage_cap"](
        OutageCapConfig(name="P4", kind="min_power_outage_cap", t_th=case["problem"]["t_th"])
    )
    phys = build_physics(compose("evaluate", argv))
    ev = evaluate_designs(
        phys.curve, torch.tensor(params, dtype=torch.float64), phys.energy, phys.coverage, "cpu", phys.flight
    )
    return {k: v.tolist() for k, v in problem.score(ev).items()}


def test_evaluate_with_a_case_reports_its_problems_verdict(tmp_path, capsys, monkeypatch):
    """uavrl.evaluate case=P4_oval: the case's family (oval) and T_th; every row's ``problem`` is P4's
    own scoring of that design (objective = average power in W, feasible = worst T_max <= 5 s), and
    the summary names the best by P4's order: the one feasible design, not the cheaper ones over the cap."""
    from uavrl.shell.app import main
    from uavrl.evaluate import ENTRY

    cfg = compose("evaluate", ["case=P4_oval"])
    assert cfg.curve.name == "oval" and cfg.problem.name == "P4" and cfg.problem.t_th == 5.0
    assert cfg.case.name == "P4_oval"
    (tmp_path / "d.csv").write_text(P4_DESIGNS)
    import uavrl.reporting.plots

    facts: list = []  # the maps' titles: P4's T_th and each design's verdict (the figures themselves: test_plots)
    monkeypatch.setattr(uavrl.reporting.plots, "plot_maps", lambda path, curve, p, pc, tmax, f: facts.append(f))
    monkeypatch.setattr(uavrl.reporting.plots, "plot_paths", lambda *a, **k: None)
    argv = ["case=P4_oval", *COARSE, f"designs={tmp_path / 'd.csv'}"]
    assert main(ENTRY, [*argv, f"hydra.run.dir={tmp_path / 'run'}"]) == 0
    assert [(f.problem, f.t_th_s, f.feasible) for f in facts] == [("P4", 5.0, True)] + [("P4", 5.0, False)] * 3
    rows = [json.loads(x) for x in (tmp_path / "run" / "results.jsonl").read_text().splitlines()]
    own = own_scores(argv, [[r["a"], r["b"]] for r in rows])
    assert [r["problem"]["feasible"] for r in rows] == own["feasible"] == [True, False, False, False]
    for r, objective, violations in zip(rows, own["objective"], own["violations"]):
        assert r["problem"]["objective"] == pytest.approx(objective, rel=1e-12) == r["avg_power_w"]
        assert r["problem"]["violations"] == violations and r["problem"]["objective_unit"] == "W"
        assert r["problem"]["name"] == "P4" and r["problem"]["t_th_s"] == 5.0
    assert min(r["avg_power_w"] for r in rows[1:]) < rows[0]["avg_power_w"]  # cheaper ones break the cap
    err = capsys.readouterr().err
    assert (
        f"uavrl.evaluate: P4 (oval), T_th = 5 s: problem P4 (min_power_outage_cap; t_th_s 5, lambda_c_w 1): "
        f"1 of 4 design(s) feasible; the best (row 1): objective {rows[0]['avg_power_w']:.6g} W, feasible "
        f"(worst T_max {rows[0]['tmax_worst_s']:.6g} s, average power {rows[0]['avg_power_w']:.6g} W)"
    ) in err, err
    # without a case: the rows as before (no verdict) and no summary of one
    facts.clear()
    assert main(ENTRY, [*COARSE, "curve=oval", "max_plots=1", f"hydra.run.dir={tmp_path / 'plain'}"]) == 0
    assert [(f.problem, f.t_th_s, f.feasible) for f in facts] == [(None, None, None)]
    plain = json.loads((tmp_path / "plain" / "results.jsonl").read_text())
    assert "problem" not in plain and plain == {k: v for k, v in rows[0].items() if k != "problem"}
    assert "problem" not in capsys.readouterr().err


def test_frontier_with_a_case_says_its_answer_on_the_front(tmp_path, capsys):
    """uavrl.frontier case=P4_oval: the front of the oval; P4's answer on it is the cheapest front
    design with worst T_max <= T_th = 5 s (read off front.json's own front), said on stdout."""
    from uavrl.shell.app import main
    from uavrl.frontier import ENTRY

    out = tmp_path / "run"
    assert main(ENTRY, ["case=P4_oval", *COARSE, "pareto.n=6", f"hydra.run.dir={out}"]) == 0
    doc = json.loads((out / "front.json").read_text())
    assert doc["curve"] == "oval"
    under = [f for f in doc["front"] if f["tmax_worst_s"] <= 5.0]
    cheapest = min(under, key=lambda f: f["avg_power_w"])
    answer = doc["problem"]
    assert answer["name"] == "P4" and answer["feasible"] and answer["feasible_on_front"] == len(under)
    assert answer["objective"] == pytest.approx(cheapest["avg_power_w"], rel=1e-12)
    assert answer["tmax_worst_s"] == cheapest["tmax_worst_s"]
    assert answer["design"] == {k: cheapest[k] for k in ("a", "b", "tau")}
    assert min(f["avg_power_w"] for f in doc["front"]) < cheapest["avg_power_w"]  # the cap binds on this front
    said = capsys.readouterr().out
    assert (
        f"P4 (oval), T_th = 5 s: problem P4 (min_power_outage_cap; t_th_s 5, lambda_c_w 1): its answer on the "
        f"front (the best of its {len(under)} feasible front design(s)): "
    ) in said, said
    assert f"objective {cheapest['avg_power_w']:.6g} W" in said
    assert main(ENTRY, [*COARSE, "curve=oval", "pareto.n=6", f"hydra.run.dir={tmp_path / 'plain'}"]) == 0
    plain = json.loads((tmp_path / "plain" / "front.json").read_text())
    assert "problem" not in plain and plain["front"] == doc["front"]
    assert "problem P4" not in capsys.readouterr().out


@pytest.mark.parametrize(
    "module,folder",
    [
        ("uavrl.train", "hydra.run.dir"),
        ("uavrl.scan", "hydra.run.dir"),
        ("uavrl.optimize", "hydra.run.dir"),
        ("uavrl.compare", "compare.dir"),
        ("uavrl.evaluate", "hydra.run.dir"),
        ("uavrl.frontier", "hydra.run.dir"),
    ],
)
def test_an_unknown_case_is_one_line_naming_the_choices(tmp_path, module, folder):
    p = run(module, ["case=nope", f"{folder}={tmp_path / 'run'}"], tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip() == f"{module}: error: unknown option case=nope: allowed {', '.join(CASES)}"
    assert not list(tmp_path.iterdir())


def test_another_problem_beside_a_case_names_the_key_the_case_sets(tmp_path):
    """case=P4_oval sets problem.t_th for its P4; problem=P1 beside it has no t_th: the one line says
    the key comes from the case (exit 2, nothing written); a key the case does not set gets no tail."""
    p = run("uavrl.train", ["case=P4_oval", "problem=P1", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip() == (
        "uavrl.train: error: unknown config key 'problem.t_th': allowed kind, name, reward_scale (case=P4_oval "
        "sets problem.t_th for the problem it picks, which the problem= beside it replaces: keep the case's "
        "problem, or leave the case out)"
    )
    assert not list(tmp_path.iterdir())
    p = run("uavrl.train", ["case=P4_oval", "+problem.zz=1", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert p.returncode == 2 and "(case=" not in p.stderr, p.stderr


def test_a_case_is_the_comparison_of_that_case(tmp_path):
    """uavrl.compare case=P4_oval: the comparison of that one case (compare.cases=[P4_oval]): its
    ground truth and every solver x seed of the preset, nothing else; refused beside compare.cases=."""
    from uavrl.compare.__main__ import one_case

    cfg = compose("compare", one_case(["compare=quick", "case=P4_oval"]))
    assert list(cfg.compare.cases) == ["P4_oval"]
    jobs = 1 + len(cfg.compare.solvers) * cfg.compare.seeds  # the scan's ground truth, then every solver x seed
    p = run(
        "uavrl.compare",
        ["compare=quick", "case=P4_oval", f"compare.dir={tmp_path / 'cmp'}", "--validate-only"],
        tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert p.stderr.startswith(f"uavrl.compare: {jobs} job(s) valid"), p.stderr
    assert not list(tmp_path.iterdir())
    p = run("uavrl.compare", ["case=P1", "compare.cases=[P2]", f"compare.dir={tmp_path / 'cmp'}"], tmp_path)
    assert p.returncode == 2 and p.stderr.strip() == (
        "uavrl.compare: error: case=P1 beside compare.cases=[P2]: a case is the comparison of that one case "
        "(compare.cases=[<name>]): give one of them"
    ), p.stderr
    assert not list(tmp_path.iterdir())


def test_a_case_that_sets_a_group_the_entry_point_lacks_names_the_cases_it_takes(tmp_path):
    """A plugin case that also picks the agent: fine for uavrl.train, one line for uavrl.scan (no
    agent there) naming the group and the cases the scan takes (the package's, not this one)."""
    (tmp_path / "case").mkdir()
    (tmp_path / "case" / "P1_ddpg.yaml").write_text(
        "# @package _global_\ndefaults:\n  - /case/case_schema@case\n  - override /problem: P1\n"
        "  - override /agent: ddpg\n\ncase:\n  name: P1_ddpg\n  label: P1 with DDPG\n  truth: scan\n"
    )
    argv = [f"hydra.searchpath=[file://{tmp_path}]", "case=P1_ddpg"]
    assert compose("train", argv).agent.name == "ddpg"
    for entry in ("scan", "evaluate", "frontier"):
        with pytest.raises(ConfigError) as e:
            compose(entry, argv)
        assert str(e.value) == (
            f"case=P1_ddpg sets agent, which python -m uavrl.{entry} does not compose: the cases "
            f"it takes: {', '.join(CASES)}"
        )
    for module in ("uavrl.scan", "uavrl.optimize"):  # on the command line: exit 2, nothing written
        out = tmp_path / "out"
        p = run(module, [*argv, f"hydra.run.dir={out}"], tmp_path)
        assert p.returncode == 2 and p.stderr.strip() == (
            f"{module}: error: case=P1_ddpg sets agent, which python -m {module} does not compose: the cases it "
            f"takes: {', '.join(CASES)}"
        ), p.stderr
        assert not out.exists()


# ---- optional extras -------------------------------------------------------------------------------
def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


OPTIONAL = {
    "wandb": "wandb",
    "tensorboard": "tensorboard",
    "optuna": "optuna",
    "pymoo": "pymoo",
    "hydra-joblib-launcher": "launchers",
    "hydra-submitit-launcher": "launchers",
}
"""Each optional package and the extra that installs it."""


def name_of(requirement: str) -> str:
    return requirement.split(">")[0].split("<")[0].split("=")[0].split("[")[0].strip()


def test_the_optional_parts_are_extras_and_make_install_installs_them():
    project = pyproject()
    extras = project["optional-dependencies"]
    assert not {name_of(r) for r in project["dependencies"]} & set(OPTIONAL)
    for package, extra in OPTIONAL.items():
        assert package in {name_of(r) for r in extras[extra]}, (package, extra)
    assert extras["all"] == [f"uavrl[{','.join(sorted(set(OPTIONAL.values()), key=list(extras).index))}]"]
    # make test runs the whole suite: it installs every optional part with the test extras
    assert '-e ".[all,test]"' in (ROOT / "Makefile").read_text()


@pytest.mark.parametrize(
    "argv,missing,line",
    [
        (
            ["logger=[csv,wandb]"],
            "wandb",
            "logger=wandb needs the optional package wandb, which is not installed: "
            "pip install 'uavrl[wandb]' (or 'uavrl[all]')",
        ),
        (
            ["logger=[csv,tensorboard]"],
            "tensorboard",
            "logger=tensorboard needs the optional package tensorboard, which "
            "is not installed: pip install 'uavrl[tensorboard]' (or 'uavrl[all]')",
        ),
    ],
)
def test_a_missing_optional_package_is_one_line_naming_its_extra(monkeypatch, capsys, argv, missing, line):
    import uavrl.core.lazy
    from uavrl.shell.app import main
    from uavrl.train import ENTRY

    monkeypatch.setattr(uavrl.core.lazy, "installed", lambda module: module != missing)
    assert main(ENTRY, [*argv, "--validate-only"]) == 2
    assert capsys.readouterr().err.strip() == f"uavrl.train: error: {line}"


def test_the_optimiser_and_the_front_that_need_an_extra_name_it(monkeypatch):
    import uavrl.core.lazy
    from uavrl.optimizers import OPTIMIZERS
    from uavrl.frontier import prepare as front_prepare
    from uavrl.solvers.baseline import prepare

    monkeypatch.setattr(uavrl.core.lazy, "installed", lambda module: module not in ("optuna", "pymoo"))
    assert OPTIMIZERS["tpe"].extra == "optuna" and not OPTIMIZERS["cmaes"].extra
    with pytest.raises(ConfigError, match=r"^optimizer=tpe needs the optional package optuna, .*'uavrl\[optuna\]'"):
        prepare(compose("optimize", ["optimizer=tpe", "env.grid_n=11", "env.dt=10"]))
    prepare(compose("optimize", ["optimizer=cmaes", "env.grid_n=11", "env.dt=10"]))  # no extra needed
    with pytest.raises(ConfigError, match=r"^pareto.method=nsga2 needs the optional package pymoo, .*'uavrl\[pymoo\]'"):
        front_prepare(compose("frontier", ["pareto.method=nsga2", "coverage.grid_n=11", "coverage.dt=10"]))


def test_a_launcher_hydra_does_not_find_names_its_extra():
    from hydra.errors import MissingConfigException

    from uavrl.core.errors import config_error_line

    e = MissingConfigException("missing", missing_cfg_file="hydra/launcher/joblib", options=["basic"])
    assert config_error_line(e) == (
        "unknown option hydra/launcher=joblib: allowed basic (hydra/launcher=joblib is "
        "installed by pip install 'uavrl[launchers]')"
    )
    e = MissingConfigException("missing", missing_cfg_file="hydra/launcher/nope", options=["basic", "joblib"])
    assert config_error_line(e) == "unknown option hydra/launcher=nope: allowed basic, joblib"


def test_the_hypervolume_is_the_area_the_boxes_cover():
    """The 2-D hypervolume (no pymoo): one box, two overlapping boxes, a dominated point that adds
    nothing, points beyond the reference that add nothing, and random fronts against a fine raster
    (pixel centres of a 2000^2 raster: the area to within a perimeter of pixels) and pymoo's HV."""
    from uavrl.solvers.front import hypervolume

    assert hypervolume(np.array([1.0]), np.array([2.0]), (3.0, 5.0)) == 6.0
    assert (
        hypervolume(np.array([1.0, 2.0]), np.array([3.0, 1.0]), (4.0, 4.0)) == 3 * 1 + 2 * 3 - 2 * 1
    )  # less the overlap
    assert hypervolume(np.array([1.0, 2.0, 3.0]), np.array([3.0, 1.0, 2.0]), (4.0, 4.0)) == 7.0
    assert hypervolume(np.array([5.0, 1.0]), np.array([0.0, 9.0]), (4.0, 4.0)) == 0.0
    rng = np.random.default_rng(0)
    n = 2000
    c = (np.arange(n) + 0.5) / n
    for _ in range(3):
        t, p = rng.random(12), rng.random(12)
        covered = ((t[:, None, None] <= c[None, :, None]) & (p[:, None, None] <= c[None, None, :])).any(0)
        assert abs(hypervolume(t, p, (1.0, 1.0)) - covered.mean()) < 4 / n
        try:
            from pymoo.indicators.hv import HV
        except ImportError:
            continue
        assert hypervolume(t, p, (1.0, 1.0)) == pytest.approx(
            HV(ref_point=np.array([1.0, 1.0]))(np.stack((t, p), -1)), rel=1e-12
        )
