"""The agent solver behind ``python -m uavrl.train`` (and the agents of ``uavrl.compare``).

Reads like TorchRL's ``sota-implementations/td3/td3.py``: :func:`build` makes the shared objective,
the environments (TorchRL ``StepCounter`` and ``RewardSum``, ``env.num_workers`` processes), the
agent (``uavrl.agents``), the update step and the replay buffer; :func:`restore` continues from a
checkpoint; :func:`loop` collects and updates (losses kept as tensors and logged as their batch
means, ``timeit`` phases and ``time/speed`` in frames/s); :func:`finish` validates and writes. Every evaluated design is tracked from the collected data; at the end the best
few are re-evaluated at the report resolution (``uavrl.reporting.results``). Writes into the run folder:
``config.yaml``, ``run.json``, the logger's metrics (``metrics/``), ``checkpoints/last.pt``,
``result.json``, ``convergence.png`` and ``learning_curve.png`` (:func:`write_curves`), ``best_maps.png``,
``best_paths.png``.
SIGINT / SIGTERM save a checkpoint and exit (130 / 143); ``resume=<run folder>`` continues it, and may
raise ``train.total_frames`` or change ``coverage.*`` (the report), ``logger.*`` and ``limits.*``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from uavrl.core import interrupt
from uavrl.agents import ALGORITHMS, AgentConfig
from uavrl.agents.update import CompileSettings
from uavrl.configuration.config import settings
from uavrl.envs.env_settings import EnvSettings
from uavrl.core.errors import ConfigError, check_choice
from uavrl.configuration.experiment import Physics, SeededSearchConfig
from uavrl.core.lazy import lazy_import
from uavrl.shell.loggers import LoggerConfig, RunMeta, chosen, make_loggers, truncate_csv_logs
from uavrl.solvers.objective import Objective
from uavrl.physics import CoverageSpec
from uavrl.problems import BestTracker, Problem
from uavrl.shell.resources import (
    FIGURE_BYTES,
    LOG_BYTES_PER_ITERATION,
    RUN_FILES_BYTES,
    Limits,
    Outputs,
    batch_that_fits,
    check_memory,
    check_time,
    checkpoint_bytes,
    mlp_parameters,
    note_imports,
    note_updates,
)
from uavrl.reporting.results import solver_result, summary_line, validate, write_figures
from uavrl.shell.runs import RunFolder
from uavrl.core.settings import setting
from uavrl.solvers.common import SEARCH_SECTIONS, search_setup
from uavrl.solvers.training_parts import (
    Checkpoint,
    History,
    Learning,
    TrainSettings,
    check_whole_batches,
    episode_metrics,
    frame_bytes,
    frames_within,
    greedy_episode,
    learner_state,
    load_learner,
    make_replay_buffer,
    track,
)

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)


@dataclass(frozen=True)
class TrainConfig(SeededSearchConfig):
    """``conf/train.yaml``: its own keys (the groups are validated by their own classes)."""

    agent: Any = None
    logger: Any = None
    train: Any = None
    compile: CompileSettings = setting(default_factory=CompileSettings, doc="torch.compile of the update step")


@dataclass
class Job:
    seed: int
    compile: CompileSettings
    phys: Physics
    problem: Problem
    env: EnvSettings
    agent: AgentConfig
    loggers: dict[str, LoggerConfig]
    """The loggers ``logger=`` selects, by name (``logger=none``: ``none``, which logs nothing)."""
    train: TrainSettings
    search: CoverageSpec
    total_frames: int
    chunk: int
    figures: bool = True
    limits: Limits | None = None
    name: str = ""
    """The solver's name in results and summaries (a comparison's ``solver.name``, e.g. ``td3_nolearn``);
    empty: the agent's."""


def prepare(cfg: DictConfig) -> Job:
    """Validate the whole config (every group, every rule across groups, the resources)."""
    base = search_setup(cfg)
    phys, problem, env, limits, search = base.phys, base.problem, base.env, base.limits, base.spec
    agent = settings(
        ALGORITHMS[check_choice("agent.name", cfg.agent.get("name"), ALGORITHMS)].Config, cfg.agent, "agent"
    )
    loggers = chosen(cfg.logger)
    t = settings(TrainSettings, cfg.train, "train")
    if t.frames_per_batch % env.batch_size:
        raise ConfigError(
            f"train.frames_per_batch={t.frames_per_batch} must be a multiple of env.batch_size={env.batch_size}"
        )
    total = t.total_frames
    if t.budget:  # whole batches within the budget
        total = frames_within(t.budget, t.frames_per_batch, env.batch_size, env.n_steps, t.eval_every, total)
    if t.frames_per_batch > total:
        raise ConfigError(
            f"train.frames_per_batch={t.frames_per_batch} exceeds train.total_frames={total}: "
            "not one batch would be collected"
        )
    check_whole_batches(total, t.frames_per_batch)  # the bar's total is what the collector gathers
    if t.updates_per_batch and agent.batch_size > total:
        raise ConfigError(
            f"agent.batch_size={agent.batch_size} exceeds train.total_frames={total}: no gradient "
            f"update could run; use agent.batch_size <= {total} (or train.updates_per_batch=0)",
            (("agent.batch_size", str(total)),),
        )
    res = base.resolution
    per = frame_bytes(phys.curve.dim, len(problem.score_keys) + 1)
    check_memory(
        min(agent.buffer_size, total) * per,
        limits,
        f"a replay buffer of {min(agent.buffer_size, total)} transitions",
        "use a smaller agent.buffer_size or train.total_frames",
    )
    check_memory(
        t.frames_per_batch * per * 4,
        limits,
        f"a collector batch of {t.frames_per_batch} frames",
        "use a smaller train.frames_per_batch",
    )
    d = phys.curve.dim  # actor d -> hidden -> d; two critics (observation, action) -> hidden -> 1
    weights = mlp_parameters(d, agent.hidden, d) + 2 * mlp_parameters(2 * d, agent.hidden, 1)
    activations = agent.batch_size * sum(agent.hidden) * 6  # forward of the nets and their targets, per update
    check_memory(
        4.0 * (5 * weights + 2 * activations),
        limits,  # float32: weights, grads, Adam x2, targets
        f"the networks (agent.hidden={list(agent.hidden)}, agent.batch_size={agent.batch_size})",
        "use smaller agent.hidden layers or a smaller agent.batch_size",
    )
    check_time(total * 1.1, res, limits, "training", "use a smaller train.total_frames or env.grid_n / a larger env.dt")
    batches = total // t.frames_per_batch - max(0, -(-t.init_random_frames // t.frames_per_batch) - 1)
    note_updates(max(0, batches) * t.updates_per_batch, d, tuple(agent.hidden), agent.batch_size)
    note_imports("torchrl.collectors", "torchrl.objectives", "torchrl.data", "torchrl.envs")
    chunk = batch_that_fits(res, limits, base.backend, max(64, env.batch_size // env.num_workers))
    return Job(
        int(cfg.seed),
        settings(CompileSettings, cfg.compile, "compile"),
        phys,
        problem,
        env,
        agent,
        loggers,
        t,
        search,
        total,
        chunk,
        base.figures,
        limits,
    )


def outputs(job: Job) -> Outputs:
    """The checkpoint (networks, optimiser state, replay buffer), the logger's scalars of every
    iteration, the figures (convergence, learning curve, best maps and paths) and the run's files."""
    frames = min(job.agent.buffer_size, job.total_frames)
    ckpt = checkpoint_bytes(
        job.phys.curve.dim, job.agent.hidden, frames, frame_bytes(job.phys.curve.dim, len(job.problem.score_keys) + 1)
    )
    logs = math.ceil(job.total_frames / job.train.frames_per_batch) * LOG_BYTES_PER_ITERATION
    figures = 4 if job.figures else 1  # convergence, learning curve, best maps, best paths
    return Outputs(
        ckpt + logs + figures * FIGURE_BYTES + RUN_FILES_BYTES,
        job.limits,
        f"training ({frames} buffered frames in the checkpoint, its logs and figures)",
        "use a smaller agent.buffer_size, agent.hidden or train.total_frames",
        figures,
    )


@dataclass(kw_only=True)
class Session(Learning):
    """A training run of :func:`build` (continued by :func:`restore`): the learner, and the tracker of every
    evaluated design with the score keys it reads."""

    tracker: BestTracker
    keys: tuple[str, ...]
    last: Any = None

    def save(self) -> None:
        """Checkpoint everything a resume needs (networks, optimisers, buffer, tracker, history, progress, RNG)."""
        self.ckpt.save(
            learner_state(
                self.algo,
                self.updater,
                self.rb,
                self.history,
                {"frames": self.frames, "iteration": self.iteration},
                tracker=self.tracker.state_dict(),
            )
        )


def build(job: Job, folder: RunFolder) -> Session:
    """The factories, as TorchRL's sota scripts: objective, environments, agent, update step, buffer, tracker."""
    from uavrl.agents import make_algorithm
    from uavrl.agents.update import Updater
    from uavrl.envs import make_env

    p, t, e = job, job.train, job.env
    torch.set_num_threads(t.torch_threads)
    torch.manual_seed(p.seed)
    objective = Objective(p.phys, p.problem, p.search, chunk=job.chunk)
    start = p.phys.design[0]
    env = make_env(objective, e.n_steps, e.step, e.start, start, e.batch_size, p.seed, e.num_workers)
    eval_env = make_env(objective, e.n_steps, e.step, "fixed", start, 1, p.seed)
    algo = make_algorithm(p.agent, env)
    return Session(
        job,
        folder,
        env,
        eval_env,
        algo,
        Updater(algo, p.compile),
        make_replay_buffer(min(p.agent.buffer_size, job.total_frames), p.agent.batch_size, p.phys.device),
        Checkpoint(folder.path),
        tracker=BestTracker(p.problem, keep=t.validate),
        keys=("feasible", *p.problem.score_keys),
    )


def restore(s: Session) -> None:
    """Continue from the checkpoint (if any); metric rows logged after it are dropped."""
    if s.ckpt.exists():
        state = s.ckpt.load()
        progress = load_learner(state, s.algo, s.updater, s.rb, s.history)
        s.tracker.load_state_dict(state["tracker"])
        s.frames, s.iteration = int(progress["frames"]), int(progress["iteration"])
        s.env.set_seed(s.job.seed + 7919 * s.iteration)  # episodes in flight restart (documented)
    truncate_csv_logs(s.folder.path, s.frames)  # rows logged after the last checkpoint (all, without one)


class LossMeans:
    """Losses of the updates of one batch kept as tensors (no host sync per update), logged as means."""

    def __init__(self) -> None:
        self.sums: dict[str, torch.Tensor] = {}
        self.counts: dict[str, int] = {}

    def add(self, losses: dict[str, torch.Tensor]) -> None:
        for name, value in losses.items():
            self.sums[name] = self.sums[name] + value if name in self.sums else value.clone()
            self.counts[name] = self.counts.get(name, 0) + 1

    def means(self) -> dict[str, float]:
        """``{"loss/<group>": mean over the batch's updates}`` (one sync per group)."""
        return {f"loss/{n}": float(v) / self.counts[n] for n, v in self.sums.items()}


def loop(s: Session, bar: Any) -> bool:
    """Collect and update until the budget is spent, counting frames on ``bar`` with the best so far;
    False when interrupted (a checkpoint is saved)."""
    import time

    from torchrl._utils import timeit
    from torchrl.collectors import Collector

    p, t = s.job, s.job.train
    remaining = p.total_frames - s.frames
    if remaining <= 0:
        return True
    timeit.reset()
    collector = Collector(
        s.env,
        s.algo.exploration,
        frames_per_batch=t.frames_per_batch,
        total_frames=remaining,
        init_random_frames=max(0, t.init_random_frames - s.frames),
        device=p.phys.device,
        auto_register_policy_transforms=False,
    )
    try:
        it = iter(collector)
        clock = time.perf_counter()
        for _ in range(len(collector)):
            with timeit("collect"):
                data = next(it)
            s.iteration += 1
            s.frames += data.numel()
            s.last = data
            track(s.tracker, data, s.keys)
            s.algo.anneal(data.numel())
            with timeit("rb - extend"):
                s.rb.extend(data.reshape(-1))
            metrics = _batch_metrics(data, s.tracker, p)
            if s.frames >= t.init_random_frames and len(s.rb) >= p.agent.batch_size:
                losses = LossMeans()
                for _ in range(t.updates_per_batch):
                    with timeit("rb - sample"):
                        sample = s.rb.sample()
                    with timeit("update"):
                        losses.add(s.updater(sample))
                metrics.update(losses.means())
            if s.iteration % t.eval_every == 0:
                with timeit("eval"):
                    episode = greedy_episode(s.algo.actor, s.eval_env, p.env.n_steps)
                track(s.tracker, episode, s.keys)
                metrics.update(episode_metrics(episode))
            now = time.perf_counter()
            metrics["time/speed"] = data.numel() / max(now - clock, 1e-9)  # frames per second of this batch
            clock = now
            s.history.add(s.frames, metrics)
            bar.set_postfix_str(s.tracker.best_words(), refresh=False)
            bar.update(data.numel())
            if s.logger is not None:
                s.logger.log_metrics(
                    {**metrics, **timeit.todict(prefix="time"), "evaluations": s.tracker.evaluations}, step=s.frames
                )
            if s.safe_point(t.checkpoint_every):
                return False
    finally:
        collector.shutdown()
    return True


def run_meta(job: Job, folder: RunFolder) -> RunMeta:
    """What the logger is told of the run: its resolved config (``config.yaml``) and experiment."""
    import yaml

    from uavrl.shell.runs import CONFIG_FILE

    config = yaml.safe_load(folder.file(CONFIG_FILE).read_text()) or {}
    case = (config.get("case") or {}).get("name")
    return RunMeta(config, job.problem.name, job.phys.curve.name, job.name or job.agent.name, job.seed, case)


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    """The training job (the paper's Algorithm 1 with TorchRL pieces): build, restore, loop, finish."""
    from torchrl._utils import logger as torchrl_logger  # (importing torchrl sets its level to INFO)

    from uavrl.core.progress import progress_bar

    torchrl_logger.setLevel(logging.WARNING)  # no coloured INFO lines ("Initialized LazyTensorStorage") on stdout
    s = build(job, folder)
    if resumed:
        restore(s)
    s.logger = make_loggers(job.loggers, folder.path, run_meta(job, folder))
    name = f"{job.problem.name}/{job.phys.curve.name}/{job.name or job.agent.name}"  # the solver as compared
    with interrupt.deferred(), progress_bar(total=job.total_frames, initial=s.frames, unit="frame", desc=name) as bar:
        if not loop(s, bar):
            return 0  # leaving the deferred block raises Interrupted: the app reports it
        if s.last is not None:  # episodes that ended at the very last step were reset (evaluated) unseen
            s.tracker.count(int(s.last["next", "done"][..., -1, :].sum()))
        s.save()
        episode = greedy_episode(s.algo.actor, s.eval_env, job.env.n_steps)
        track(s.tracker, episode, s.keys)
        if s.history.last_frames("eval/objective") != s.frames:  # the policy's last word, unless just drawn
            s.history.add(s.frames, episode_metrics(episode))
        bar.set_postfix_str(s.tracker.best_words())  # the final greedy episode's design counts too
        greedy = [float(x) for x in episode["next", "params"].reshape(-1, job.phys.curve.dim)[-1]]
    s.tracker.close_trace()
    finish(job, folder, s.tracker, greedy, s.updater, s.frames, s.history)
    return 0


def _batch_metrics(data: Any, tracker: BestTracker, p: Job) -> dict[str, float]:
    nxt = data["next"]
    out = {
        "train/reward": float(nxt["reward"].mean()),
        "train/objective_mean": float(nxt["objective"].mean()),
        "train/feasible_share": float(nxt["feasible"].float().mean()),
    }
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


def finish(
    job: Job,
    folder: RunFolder,
    tracker: BestTracker,
    greedy: list[float],
    updater: Any,
    frames: int,
    history: History | None = None,
) -> None:
    """Validate the best designs at the report resolution; write result.json and the figures."""
    from uavrl.problems import Candidate

    p = job
    val = validate(p.phys, p.problem, tracker.candidates())
    greedy_val = validate(p.phys, p.problem, [Candidate(greedy, {}, 0)])
    result = solver_result(
        "agent",
        p.name or p.agent.name,
        p.phys,
        p.problem,
        tracker,
        val,
        p.search,
        p.seed,
        greedy_final=greedy_val.record(0, p.problem),
        frames=frames,
        gradient_updates=updater.count,
        group_steps=dict(updater.steps),
    )
    folder.write_json("result.json", result.to_json())
    if p.figures:
        write_figures(folder, p.phys, val, result)
        write_curves(p, folder, tracker, history or History(), frames, updater.count)
    print(summary_line(result, folder.path))


def write_curves(p: Job, folder: RunFolder, tracker: BestTracker, history: History, frames: int, updates: int) -> None:
    """``convergence.png`` (the best so far against evaluations, as every solver draws it) and
    ``learning_curve.png`` (reward, the greedy episodes, losses, feasibility against frames)."""
    from uavrl.reporting.plots import plot_best_so_far, plot_training

    who = f"{p.name or p.agent.name} on {p.problem.name}/{p.phys.curve.name}"
    plot_best_so_far(
        folder.file("convergence.png"),
        tracker.trace,
        p.problem,
        f"{who}: best so far in {p.problem.name}'s order (training resolution)",
    )
    t, e = p.train, p.env
    why = (
        "no gradient update: train.updates_per_batch=0"
        if not t.updates_per_batch
        else f"no gradient update yet: they start after train.init_random_frames={t.init_random_frames} frames\n"
        f"with agent.batch_size={p.agent.batch_size} transitions stored"
    )
    ended = (
        f"no training episode ended in {frames} frames\n(an episode: env.n_steps={e.n_steps} steps "
        f"of env.batch_size={e.batch_size} designs)"
    )
    plot_training(
        folder.file("learning_curve.png"),
        history.points,
        p.problem,
        f"{who}: {updates} gradient updates",
        frames,
        {"loss/": why, "train/episode_reward": ended},
    )


def check_resumable(folder: RunFolder) -> None:
    """A checkpoint that cannot be read is refused before the run is touched."""
    ckpt = Checkpoint(folder.path)
    if ckpt.exists():
        ckpt.load()


MAY_CHANGE = (
    "train.total_frames",
    "train.budget",
    "train.checkpoint_every",
    "train.eval_every",
    "train.validate",
    "coverage",
    "logger",
    "limits",
    "figures",
)
"""Keys a resumed training may change: the budget and rhythm, the report resolution, the logger, the limits."""
SECTIONS = (*SEARCH_SECTIONS, "agent", "logger", "train")
"""The config groups ``prepare`` validates with their settings classes (``Entry.sections``)."""
