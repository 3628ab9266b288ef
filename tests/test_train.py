"""The RL layer: env specs, config composition, and the real ``python -m uavrl.train`` entry point."""

import json
import os
import signal
from pathlib import Path

import pytest
from helpers import TRAIN_QUICK, entry_process, interrupted, refused, uavrl
from torchrl.envs.utils import check_env_specs

from uavrl.configuration.config import compose
from uavrl.envs import make_env
from uavrl.solvers.objective import Objective, search_spec
from uavrl.train import prepare

PROBLEMS = ["P1", "P2", "P3a", "P3b", "P4"]

TINY = [*TRAIN_QUICK, "logger=csv"]
ENV = {**os.environ, "WANDB_MODE": "disabled"}


@pytest.mark.parametrize("problem", list(PROBLEMS))
@pytest.mark.parametrize("curve", ["spiral", "oval"])
@pytest.mark.parametrize("agent", ["td3", "ddpg"])
def test_config_composes_and_validates(problem, curve, agent):
    cfg = compose("train", [f"problem={problem}", f"curve={curve}", f"agent={agent}"])
    plan = prepare(cfg)
    assert plan.problem.name == problem and plan.phys.curve.name == curve and plan.agent.name == agent


def test_problem_picks_the_papers_curve_unless_told():
    assert compose("train", ["problem=P2"]).curve.name == "oval"
    assert compose("train", ["problem=P3b", "curve=spiral"]).curve.name == "spiral"


@pytest.mark.parametrize("curve,problem", [("spiral", "P1"), ("oval", "P4")])
@pytest.mark.parametrize("batch", [None, 16])
def test_check_env_specs(curve, problem, batch):
    cfg = compose("train", [f"problem={problem}", f"curve={curve}", "env.grid_n=11", "env.dt=10"])
    plan = prepare(cfg)
    objective = Objective(plan.phys, plan.problem, search_spec(plan.phys, plan.env))
    if batch is None:  # batch_size [] as well
        from uavrl.envs import DesignEnv

        env = DesignEnv(objective, batch_size=())
    else:
        env = make_env(objective, n_steps=3, batch=batch)
    check_env_specs(env)
    td = env.rollout(7, break_when_any_done=False)
    # truncation, not termination, at the step limit; the box (and a <= b) always hold
    assert not bool(td["next", "terminated"].any())
    lo, hi = plan.phys.box
    p = td["next", "params"]
    assert bool((p >= lo - 1e-9).all() and (p <= hi + 1e-9).all())
    if curve == "oval":
        assert bool((p[..., 0] <= p[..., 1]).all())


def train(args, tmp_path, name="run", timeout=300):
    """``uavrl.train`` into ``tmp_path/name``, in this process (:func:`helpers.uavrl`)."""
    out = tmp_path / name
    return uavrl("train", f"hydra.run.dir={out}", *args, cwd=tmp_path, timeout=timeout), out


@pytest.mark.parametrize("problem", list(PROBLEMS))
@pytest.mark.parametrize("agent", ["td3", "ddpg"])
def test_smoke_run(tmp_path, problem, agent):
    p, out = train([f"problem={problem}", f"agent={agent}", *TINY], tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads((out / "result.json").read_text())
    for key in (
        "avg_power_w",
        "tmax_worst_s",
        "coverage_min",
        "coverage_mean",
        "hole_fraction",
        "objective",
        "feasible",
    ):
        assert key in res["best"] and key in res["greedy_final"]
    assert res["frames"] == 128 and res["wall_time_s"] > 0
    # every evaluation counted: 128 frames (8 steps of 16 designs); 16 resets at the start and after
    # each of the two episodes that end (steps 3 and 6); two greedy episodes (after batch 2 and at
    # the end) of one reset and 3 steps
    assert res["evaluations"] == 128 + 16 * (1 + 8 // 3) + 4 * (128 // 64 // 2 + 1)
    for f in (
        "config.yaml",
        "checkpoints/last.pt",
        "convergence.png",
        "learning_curve.png",
        "best_maps.png",
        "best_paths.png",
    ):
        assert (out / f).is_file(), f
    assert (out / "metrics" / "scalars" / "train" / "objective_best.csv").is_file()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["agent.lr_actor=-1"], "agent.lr_actor=-1 is out of range"),
        (["problem=P9"], "unknown option problem=P9"),
        (["agent.lrr=1"], "unknown config key 'agent.lrr'"),
        (["problem=P1", "problem.t_th=3"], "unknown config key 'problem.t_th'"),
        (["curve.k=0"], "curve.k=0 is out of range"),
        (["env.n_steps=0"], "env.n_steps=0 is out of range"),
        (["agent.policy_delay=0"], "agent.policy_delay=0 is out of range"),
        (["-m", "problem=P4", "problem.t_th=1,-4"], "problem.t_th=-4 is out of range"),
    ],
)
def test_bad_override_exits_2_with_one_line(tmp_path, args, needle):
    p, out = train(args, tmp_path)
    refused(p, "train", needle)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def _steps(run: Path) -> list[int]:
    return [int(float(r.split(",")[0])) for r in (run / "metrics/scalars/train/objective_best.csv").read_text().split()]


def test_kill_and_resume(tmp_path):
    # A real run, interrupted with SIGINT after a few iterations, then resumed to the same budget.
    args = ["problem=P1", *TINY, "train.total_frames=1280", "train.checkpoint_every=1"]
    out = tmp_path / "run"
    code, err = interrupted("train", [f"hydra.run.dir={out}", *args], out / "metrics/scalars/train/objective_best.csv")
    assert code == 128 + signal.SIGINT, err[-2000:]
    assert "Traceback" not in err and (out / "checkpoints/last.pt").is_file()
    first = _steps(out)
    assert 0 < first[-1] < 1280 and not (out / "result.json").exists()
    p = entry_process("train", f"resume={out}", env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    steps = _steps(out)
    assert steps == list(range(64, 1280 + 1, 64))  # every batch logged once: none lost, none repeated
    assert json.loads((out / "result.json").read_text())["frames"] == 1280
