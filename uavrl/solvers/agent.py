"""The agent solver behind ``python -m uavrl.train`` (and the agents of ``uavrl.compare``).

Reads like TorchRL's ``sota-implementations/td3/td3.py``: build the physics, the problem and the
shared objective; the environment (TorchRL ``StepCounter`` and ``RewardSum``, ``env.num_workers``
processes), the agent (``uavrl.agents``), the collector, the replay buffer and the update step; then
collect and update. Every evaluated design is tracked from the collected data; at the end the best
few are re-evaluated at the report resolution (``uavrl.results``). Writes into the run folder:
``config.yaml``, ``run.json``, the logger's metrics (``metrics/``), ``checkpoints/last.pt``,
``result.json``, ``learning_curve.png``, ``best_maps.png``, ``best_paths.png``.
SIGINT / SIGTERM save a checkpoint and exit (130 / 143); ``resume=<run folder>`` continues it, and may
raise ``train.total_frames`` or change ``coverage.*`` (the report), ``logger.*`` and ``limits.*``.
"""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import dataclass
from typing import Any

import torch
from omegaconf import DictConfig

from uavrl import interrupt
from uavrl.agents import ALGORITHMS, AgentConfig
from uavrl.agents.update import CompileSettings
from uavrl.config import settings
from uavrl.envs.settings import EnvSettings
from uavrl.errors import ConfigError, check_choice
from uavrl.experiment import Physics, SeededSearchConfig
from uavrl.loggers import LOGGERS, LoggerConfig, truncate_csv_logs
from uavrl.objective import Objective
from uavrl.physics import CoverageSpec
from uavrl.problems import BestTracker, Problem
from uavrl.resources import (
    FIGURE_BYTES,
    LOG_BYTES_PER_ITERATION,
    RUN_FILES_BYTES,
    Limits,
    Outputs,
    batch_that_fits,
    check_memory,
    check_time,
    checkpoint_bytes,
)
from uavrl.results import solver_result, summary_line, validate, write_figures
from uavrl.runs import RunFolder
from uavrl.settings import setting
from uavrl.solvers.common import search_setup
from uavrl.training import (
    Checkpoint,
    TrainSettings,
    buffer_state,
    frame_bytes,
    frames_within,
    greedy_episode,
    load_buffer,
    make_replay_buffer,
    track,
)


@dataclass(frozen=True)
class TrainConfig(SeededSearchConfig):
    """``conf/train.yaml``: its own keys (the groups are validated by their own classes)."""

    agent: Any = None
    logger: Any = None
    train: Any = None
    compile: CompileSettings = setting(default_factory=CompileSettings, doc="torch.compile of the update step")


@dataclass
class Plan:
    seed: int
    compile: CompileSettings
    phys: Physics
    problem: Problem
    env: EnvSettings
    agent: AgentConfig
    logger: LoggerConfig
    train: TrainSettings
    search: CoverageSpec
    total_frames: int
    chunk: int
    figures: bool = True
    limits: Limits | None = None


def prepare(cfg: DictConfig) -> Plan:
    """Validate the whole config (every group, every rule across groups, the resources)."""
    base = search_setup(cfg)
    phys, problem, env, limits, search = base.phys, base.problem, base.env, base.limits, base.spec
    agent = settings(ALGORITHMS[check_choice("agent.name", cfg.agent.get("name"), ALGORITHMS)].Config, cfg.agent, "agent")
    logger = settings(LOGGERS[check_choice("logger.name", cfg.logger.get("name"), LOGGERS)].Config, cfg.logger, "logger")
    t = settings(TrainSettings, cfg.train, "train")
    if t.frames_per_batch % env.batch_size:
        raise ConfigError(f"train.frames_per_batch={t.frames_per_batch} must be a multiple of "
                          f"env.batch_size={env.batch_size}")
    total = t.total_frames
    if t.budget:
        total = frames_within(t.budget, t.frames_per_batch, env.batch_size, env.n_steps, t.eval_every, total)
    if t.frames_per_batch > total:
        raise ConfigError(f"train.frames_per_batch={t.frames_per_batch} exceeds train.total_frames={total}: "
                          "not one batch would be collected")
    if t.updates_per_batch and agent.batch_size > total:
        raise ConfigError(f"agent.batch_size={agent.batch_size} exceeds train.total_frames={total}: no gradient "
                          f"update could run; use agent.batch_size <= {total} (or train.updates_per_batch=0)")
    res = base.resolution
    per = frame_bytes(phys.curve.dim, len(problem.score_keys) + 1)
    check_memory(min(agent.buffer_size, total) * per, limits, f"a replay buffer of {min(agent.buffer_size, total)} "
                 "transitions", "use a smaller agent.buffer_size or train.total_frames")
    check_memory(t.frames_per_batch * per * 4, limits, f"a collector batch of {t.frames_per_batch} frames",
                 "use a smaller train.frames_per_batch")
    check_time(total * 1.1, res, limits, "training", "use a smaller train.total_frames or env.grid_n / a larger env.dt")
    chunk = batch_that_fits(res, limits, base.backend, max(64, env.batch_size // env.num_workers))
    return Plan(int(cfg.seed), settings(CompileSettings, cfg.compile, "compile"), phys, problem, env, agent, logger, t,
                search, total, chunk, base.figures, limits)


def outputs(plan: Plan) -> Outputs:
    """The checkpoint (networks, optimiser state, replay buffer), the logger's scalars of every
    iteration, the figures (learning curve, best maps and paths) and the run's files."""
    frames = min(plan.agent.buffer_size, plan.total_frames)
    ckpt = checkpoint_bytes(plan.phys.curve.dim, plan.agent.hidden, frames,
                            frame_bytes(plan.phys.curve.dim, len(plan.problem.score_keys) + 1))
    logs = math.ceil(plan.total_frames / plan.train.frames_per_batch) * LOG_BYTES_PER_ITERATION
    return Outputs(ckpt + logs + (3 if plan.figures else 1) * FIGURE_BYTES + RUN_FILES_BYTES, plan.limits,
                   f"training ({frames} buffered frames in the checkpoint, its logs and figures)",
                   "use a smaller agent.buffer_size, agent.hidden or train.total_frames")


def run(plan: Plan, folder: RunFolder, resumed: bool) -> int:
    """The training job (the paper's Algorithm 1 with TorchRL pieces)."""
    from torchrl._utils import timeit
    from torchrl.collectors import Collector

    from uavrl.agents import make_algorithm
    from uavrl.agents.update import Updater
    from uavrl.envs import make_env

    logging.getLogger("torchrl").setLevel(logging.WARNING)
    p, t, e = plan, plan.train, plan.env
    seed = p.seed
    torch.set_num_threads(t.torch_threads)
    torch.manual_seed(seed)
    objective = Objective(p.phys, p.problem, p.search, chunk=plan.chunk)
    start = p.phys.design[0]
    env = make_env(objective, e.n_steps, e.step, e.start, start, e.batch_size, seed, e.num_workers)
    eval_env = make_env(objective, e.n_steps, e.step, "fixed", start, 1, seed)
    algo = make_algorithm(p.agent, env)
    updater = Updater(algo, p.compile)
    rb = make_replay_buffer(min(p.agent.buffer_size, plan.total_frames), p.agent.batch_size, p.phys.device)
    tracker = BestTracker(p.problem, keep=t.validate)
    keys = ("feasible", *p.problem.score_keys)
    ckpt = Checkpoint(folder.path)
    frames = iteration = 0
    if resumed and ckpt.exists():
        state = ckpt.load()
        algo.load_state_dict(state["algorithm"])
        updater.load_state_dict(state["updater"])
        load_buffer(rb, state["buffer"])
        tracker.load_state_dict(state["tracker"])
        frames, iteration = int(state["progress"]["frames"]), int(state["progress"]["iteration"])
        torch.set_rng_state(state["torch_rng"])
        env.set_seed(seed + 7919 * iteration)  # episodes in flight restart (documented)
    if resumed:  # rows logged after the last checkpoint (all of them, without one) are dropped
        truncate_csv_logs(folder.path, frames)

    def save() -> None:
        ckpt.save({"algorithm": algo.state_dict(), "updater": updater.state_dict(), "buffer": buffer_state(rb),
                   "tracker": tracker.state_dict(), "progress": {"frames": frames, "iteration": iteration},
                   "torch_rng": torch.get_rng_state()})

    logger = LOGGERS[p.logger.name].make(p.logger, folder.path)
    remaining = plan.total_frames - frames
    timeit.reset()
    from tqdm import tqdm

    bar = tqdm(total=plan.total_frames, initial=frames, desc=f"{p.problem.name}/{p.phys.curve.name}/{p.agent.name}",
               unit="frame", file=sys.stderr)
    last = None
    with interrupt.deferred():
        if remaining > 0:
            collector = Collector(env, algo.exploration, frames_per_batch=t.frames_per_batch, total_frames=remaining,
                                  init_random_frames=max(0, t.init_random_frames - frames), device=p.phys.device,
                                  auto_register_policy_transforms=False)
            try:
                it = iter(collector)
                for _ in range(len(collector)):
                    with timeit("collect"):
                        data = next(it)
                    iteration += 1
                    frames += data.numel()
                    last = data
                    track(tracker, data, keys)
                    algo.anneal(data.numel())
                    with timeit("rb - extend"):
                        rb.extend(data.reshape(-1))
                    metrics = _batch_metrics(data, tracker, p)
                    if frames >= t.init_random_frames and len(rb) >= p.agent.batch_size:
                        for _ in range(t.updates_per_batch):
                            with timeit("rb - sample"):
                                sample = rb.sample()
                            with timeit("update"):
                                losses = updater(sample)
                            for name, value in losses.items():
                                metrics[f"loss/{name}"] = float(value)
                    if iteration % t.eval_every == 0:
                        with timeit("eval"):
                            episode = greedy_episode(algo.actor, eval_env, e.n_steps)
                        track(tracker, episode, keys)
                        metrics["eval/reward"] = float(episode["next", "reward"].sum())
                        metrics["eval/objective"] = float(episode["next", "objective"][..., -1, 0])
                    bar.update(data.numel())
                    best = tracker.best
                    bar.set_postfix_str(f"best {best.objective:.5g} {p.problem.unit}" if best else "")
                    if logger is not None:
                        logger.log_metrics({**metrics, **timeit.todict(prefix="time"),
                                            "evaluations": tracker.evaluations}, step=frames)
                    interrupt.pause_point("iteration")
                    if iteration % t.checkpoint_every == 0 or interrupt.requested():
                        save()
                    if interrupt.requested():
                        break
            finally:
                collector.shutdown()
                bar.close()
        if interrupt.requested():
            return 0  # leaving the deferred block raises Interrupted: the app reports it
        if last is not None:  # episodes that ended at the very last step were reset (evaluated) unseen
            tracker.count(int(last["next", "done"][..., -1, :].sum()))
        save()
        episode = greedy_episode(algo.actor, eval_env, e.n_steps)
        track(tracker, episode, keys)
        greedy = [float(x) for x in episode["next", "params"].reshape(-1, p.phys.curve.dim)[-1]]
    tracker.close_trace()
    finish(plan, folder, tracker, greedy, updater, frames)
    return 0


def _batch_metrics(data: Any, tracker: BestTracker, p: Plan) -> dict[str, float]:
    nxt = data["next"]
    out = {"train/reward": float(nxt["reward"].mean()), "train/objective_mean": float(nxt["objective"].mean())}
    ends = nxt["done"].reshape(-1)
    if bool(ends.any()):
        out["train/episode_reward"] = float(nxt["episode_reward"].reshape(-1)[ends].mean())
    best = tracker.best
    if best is not None:
        out["train/objective_best"] = best.objective
        out["train/best_feasible"] = float(best.feasible)
        out.update({f"design/best_{n}": v for n, v in zip(p.phys.curve.param_names, best.params)})
    if tracker.least_tmax is not None:
        out["train/tmax_worst_min_s"] = float(tracker.least_tmax.scores["tmax_worst_s"])
    return out


def finish(plan: Plan, folder: RunFolder, tracker: BestTracker, greedy: list[float], updater: Any, frames: int) -> None:
    """Validate the best designs at the report resolution; write result.json and the figures."""
    from uavrl.plots import plot_learning_curve
    from uavrl.problems import Candidate

    p = plan
    val = validate(p.phys, p.problem, tracker.candidates())
    greedy_val = validate(p.phys, p.problem, [Candidate(greedy, {}, 0)])
    result = solver_result("agent", p.agent.name, p.phys, p.problem, tracker, val, p.search, p.seed,
                           greedy_final=greedy_val.record(0, p.problem), frames=frames,
                           gradient_updates=updater.count, group_steps=dict(updater.steps))
    folder.write_json("result.json", result)
    if p.figures:
        write_figures(folder, p.phys, val)
        plot_learning_curve(folder.file("learning_curve.png"), [(x.evaluations, x.objective) for x in tracker.trace],
                            f"{p.problem.name} best objective [{p.problem.unit}]")
    print(summary_line(result))


def check_resumable(folder: RunFolder) -> None:
    """A checkpoint that cannot be read is refused before the run is touched."""
    ckpt = Checkpoint(folder.path)
    if ckpt.exists():
        ckpt.load()


MAY_CHANGE = ("train.total_frames", "train.budget", "train.checkpoint_every", "train.eval_every", "train.validate",
              "coverage", "logger", "limits", "figures")
"""Keys a resumed training may change: the budget and rhythm, the report resolution, the logger, the limits."""
