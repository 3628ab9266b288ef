"""Train one policy across a distribution of scenarios: ``python -m uavrl.amortize [train] context=default``.

The contextual environment (:mod:`uavrl.amortize.env`: each row its own scenario, one step per
episode) with the same agents (``agent=td3|ddpg``), collector, replay buffer and update step as
``uavrl.train``. Every ``train.eval_every`` batches the greedy policy answers a fixed validation set of
``validation`` contexts drawn from the same distribution (a seed of its own). Writes into the run folder:
``config.yaml``, ``run.json``, the logger's metrics, ``checkpoints/last.pt`` (resumable: ``resume=<run
folder>``, SIGINT / SIGTERM save and exit 130 / 143), ``policy.pt`` (what ``query`` and ``judge`` read:
the actor, the resolved config, the feature layout), ``result.json`` and ``learning_curve.png``.
The policy's other commands: ``python -m uavrl.amortize query --help`` (answer one scenario) and
``python -m uavrl.amortize judge --help`` (held-out scenarios against per-query CMA-ES); docs/amortized.md.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from uavrl.core import interrupt
from uavrl.agents import ALGORITHMS, AgentConfig
from uavrl.amortize.context import FEATURES, ContextSettings
from uavrl.amortize.space import ContextSpace
from uavrl.configuration.config import settings
from uavrl.envs.env_settings import EnvSettings
from uavrl.core.errors import ConfigError, check_choice
from uavrl.configuration.experiment import Physics, SeededSearchConfig
from uavrl.core.lazy import lazy_import
from uavrl.shell.loggers import LoggerConfig, RunMeta, chosen, make_loggers, truncate_csv_logs
from uavrl.physics import CoverageSpec
from uavrl.problems import Problem
from uavrl.shell.resources import Limits, check_time
from uavrl.shell.runs import CONFIG_FILE, RunFolder
from uavrl.core.settings import setting
from uavrl.solvers.training_parts import Checkpoint, Learning, TrainSettings, check_whole_batches, make_replay_buffer
from uavrl.solvers.common import SEARCH_SECTIONS, search_setup

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)

POLICY_FILE = "policy.pt"
POLICY_FORMAT = 1
"""The layout of ``policy.pt``: a file of another format (or another feature layout) is refused."""
VALIDATION_SEED = 1_000_003
"""Offset of the validation set's seed from the run's (its contexts are drawn apart from training's)."""
CAP_KIND = "min_power_outage_cap"


@dataclass(frozen=True)
class AmortizeConfig(SeededSearchConfig):
    """``conf/amortize.yaml``: its own keys (the groups are validated by their own classes)."""

    agent: Any = None
    logger: Any = None
    train: Any = None
    context: Any = None
    blind: bool = setting(False, doc="the context-blind ablation: the policy sees zeros instead of the context")
    validation: int = setting(
        32, doc="contexts of the fixed validation set the greedy policy answers", ge=1, le=4096, integer=True
    )
    reward: str = setting(
        "log",
        doc="log: -ln(P4's reward objective / the level-flight floor) | problem: P4's reward "
        "(eq. 22-23) as uavrl.train uses it",
        choices=("log", "problem"),
    )


@dataclass
class Job:
    seed: int
    phys: Physics
    problem: Problem
    env: EnvSettings
    agent: AgentConfig
    loggers: dict[str, LoggerConfig]
    train: TrainSettings
    search: CoverageSpec
    space: ContextSpace
    blind: bool
    validation: int
    reward: str
    limits: Limits | None = None
    figures: bool = True


def check_cap_problem(problem: Problem) -> None:
    """The context sets the cap on T_max: the problem must be P4's kind."""
    if problem.kind != CAP_KIND:
        raise ConfigError(
            f"problem.kind={problem.kind}: a context sets the cap T_th on every point's T_max, so "
            f"amortised planning poses P4: allowed problem=P4 (problem.kind={CAP_KIND})"
        )


OVAL_SEARCH = ["a", "b", "tau"]
"""``curve.search`` of conf/amortize.yaml: the oval with its period."""


def check_search_names(cfg: DictConfig) -> None:
    """``curve=<another family>`` keeps conf/amortize.yaml's oval search: say what to give instead."""
    from uavrl.physics import CURVES

    name = cfg.curve.get("name")
    if name != "oval" and name in CURVES and list(cfg.curve.get("search") or []) == OVAL_SEARCH:
        params = [p.name for p in CURVES[name].params]
        raise ConfigError(
            f"curve.search=[{','.join(OVAL_SEARCH)}] is the oval's (conf/amortize.yaml): with "
            f"curve={name} name its parameters ({', '.join(params)}), e.g. "
            f"curve.search=[{','.join(p for p in params if p != 'turns')}]"
        )


def prepare(cfg: DictConfig) -> Job:
    """Validate the whole config (every group, the family across the distribution, the budget)."""
    settings(AmortizeConfig, cfg, "")
    check_search_names(cfg)
    base = search_setup(cfg)
    check_cap_problem(base.problem)
    dist = settings(ContextSettings, cfg.context, "context")
    space = ContextSpace(base.phys, dist)
    agent = settings(
        ALGORITHMS[check_choice("agent.name", cfg.agent.get("name"), ALGORITHMS)].Config, cfg.agent, "agent"
    )
    t = settings(TrainSettings, cfg.train, "train")
    e = base.env
    if t.budget:
        raise ConfigError(
            f"train.budget={t.budget}: amortised training counts frames (one evaluation each): "
            "use train.total_frames and train.budget=0"
        )
    if t.frames_per_batch % e.batch_size:
        raise ConfigError(
            f"train.frames_per_batch={t.frames_per_batch} must be a multiple of env.batch_size={e.batch_size}"
        )
    if t.frames_per_batch > t.total_frames:
        raise ConfigError(f"train.frames_per_batch={t.frames_per_batch} exceeds train.total_frames={t.total_frames}")
    check_whole_batches(t.total_frames, t.frames_per_batch)
    if t.updates_per_batch and agent.batch_size > t.total_frames:
        raise ConfigError(
            f"agent.batch_size={agent.batch_size} exceeds train.total_frames={t.total_frames}: no "
            f"gradient update could run"
        )
    validation = int(cfg.validation)
    check_time(
        (t.total_frames + validation * math.ceil(t.total_frames / t.frames_per_batch / t.eval_every)) * 1.5,
        base.resolution,
        base.limits,
        "amortised training",
        "use a smaller train.total_frames or env.grid_n / a larger env.dt",
    )
    return Job(
        int(cfg.seed),
        base.phys,
        base.problem,
        e,
        agent,
        chosen(cfg.logger),
        t,
        base.spec,
        space,
        bool(cfg.blind),
        validation,
        str(cfg.reward),
        base.limits,
        base.figures,
    )


def validation_contexts(job: Job) -> Any:
    """The fixed validation set: ``job.validation`` contexts from the run's seed + :data:`VALIDATION_SEED`."""
    g = torch.Generator().manual_seed(job.seed + VALIDATION_SEED)
    return job.space.dist.sample(job.validation, g)


@dataclass(kw_only=True)
class Session(Learning):
    """An amortised training run: the learner, with the evaluations and seconds counted across resumes."""

    evaluations: int = 0
    seconds: float = 0.0

    def save(self) -> None:
        from uavrl.solvers.training_parts import learner_state

        self.ckpt.save(
            learner_state(
                self.algo,
                self.updater,
                self.rb,
                self.history,
                {
                    "frames": self.frames,
                    "iteration": self.iteration,
                    "evaluations": self.evaluations,
                    "seconds": self.seconds,
                },
            )
        )


def build(job: Job, folder: RunFolder) -> Session:
    from uavrl.agents import make_algorithm
    from uavrl.agents.update import Updater
    from uavrl.amortize.env import ContextEnv

    p = job
    torch.set_num_threads(p.train.torch_threads)
    torch.manual_seed(p.seed)
    env = ContextEnv(p.space, p.problem, p.search, p.env.batch_size, seed=p.seed, blind=p.blind, reward=p.reward)
    eval_env = ContextEnv(
        p.space, p.problem, p.search, p.validation, fixed=validation_contexts(p), blind=p.blind, reward=p.reward
    )
    algo = make_algorithm(p.agent, env)
    rb = make_replay_buffer(min(p.agent.buffer_size, p.train.total_frames), p.agent.batch_size, "cpu")
    return Session(p, folder, env, eval_env, algo, Updater(algo), rb, Checkpoint(folder.path, tracked=False))


def restore(s: Session) -> None:
    from uavrl.solvers.training_parts import load_learner

    if s.ckpt.exists():
        prog = load_learner(s.ckpt.load(), s.algo, s.updater, s.rb, s.history)
        s.frames, s.iteration = int(prog["frames"]), int(prog["iteration"])
        s.evaluations, s.seconds = int(prog.get("evaluations", 0)), float(prog.get("seconds", 0.0))
        s.env.set_seed(s.job.seed + 7919 * s.iteration)
    truncate_csv_logs(s.folder.path, s.frames)


def greedy(actor: Any, env: Any) -> Any:
    """The deterministic policy's answers to the environment's contexts (one step)."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return env.rollout(1, actor, break_when_any_done=False)


def answer_metrics(nxt: Any, prefix: str) -> dict[str, float]:
    """Mean reward, share feasible and the mean power (W) of the feasible answers of a step's ``next``."""
    feasible = nxt["feasible"].reshape(-1)
    power = nxt["avg_power_w"].reshape(-1)
    reward = "train/episode_reward" if prefix == "train" else f"{prefix}/reward"  # (one step: the episode's reward)
    out = {reward: float(nxt["reward"].mean()), f"{prefix}/feasible_share": float(feasible.float().mean())}
    if bool(feasible.any()):
        out[f"{prefix}/power_w"] = float(power[feasible].mean())
    return out


def loop(s: Session, bar: Any) -> bool:
    """Collect and update until ``train.total_frames``; False when interrupted (a checkpoint is saved)."""
    from torchrl.collectors import Collector

    from uavrl.solvers.training import LossMeans

    p, t = s.job, s.job.train
    remaining = t.total_frames - s.frames
    if remaining <= 0:
        return True
    collector = Collector(
        s.env,
        s.algo.exploration,
        frames_per_batch=t.frames_per_batch,
        total_frames=remaining,
        init_random_frames=max(0, t.init_random_frames - s.frames),
        device="cpu",
        auto_register_policy_transforms=False,
    )
    try:
        it = iter(collector)
        clock = time.perf_counter()
        for _ in range(len(collector)):
            data = next(it)
            s.iteration += 1
            s.frames += data.numel()
            s.evaluations += data.numel()
            s.algo.anneal(data.numel())
            s.rb.extend(data.reshape(-1))
            metrics = answer_metrics(data["next"], "train")
            if s.frames >= t.init_random_frames and len(s.rb) >= p.agent.batch_size:
                losses = LossMeans()
                for _ in range(t.updates_per_batch):
                    losses.add(s.updater(s.rb.sample()))
                metrics.update(losses.means())
            if s.iteration % t.eval_every == 0:
                metrics.update(answer_metrics(greedy(s.algo.actor, s.eval_env)["next"], "eval"))
                s.evaluations += p.validation
            now = time.perf_counter()
            s.seconds += now - clock
            clock = now
            s.history.add(s.frames, metrics)
            if s.logger is not None:
                s.logger.log_metrics({**metrics, "evaluations": s.evaluations}, step=s.frames)
            shown = s.history.points.get("eval/feasible_share")
            if shown:
                bar.set_postfix_str(f"validation feasible {shown[-1][1]:.0%}", refresh=False)
            bar.update(data.numel())
            if s.safe_point(t.checkpoint_every):
                return False
    finally:
        collector.shutdown()
    return True


def policy_state(job: Job, folder: RunFolder, actor: Any) -> dict[str, Any]:
    """What ``policy.pt`` holds: the actor's weights, the resolved config, the layout of its input and output."""
    import yaml

    config = yaml.safe_load(folder.file(CONFIG_FILE).read_text()) or {}
    return {
        "format": POLICY_FORMAT,
        "features": list(FEATURES),
        "family": job.phys.curve.name,
        "search": list(job.phys.space.names),
        "blind": job.blind,
        "config": config,
        "actor": {k: v.detach().cpu() for k, v in actor.state_dict().items()},
    }


def policy_path(given: str | None, key: str = "policy") -> Path:
    """The ``policy.pt`` that ``given`` names (the file, or a run folder of ``python -m uavrl.amortize``)."""
    if not given:
        raise ConfigError(f"{key}=null: allowed a run folder of python -m uavrl.amortize (or its {POLICY_FILE})")
    path = Path(str(given))
    if path.is_dir():
        path = path / POLICY_FILE
    if not path.is_file():
        raise ConfigError(
            f"{key}={given}: no {POLICY_FILE} there: allowed a finished run folder of "
            "python -m uavrl.amortize (or its policy file)"
        )
    return path


def save_policy(folder: RunFolder, state: dict[str, Any]) -> None:
    """``policy.pt``, written atomically (never through a link planted where it belongs)."""
    import io

    from uavrl.shell.runs import atomic_write

    buf = io.BytesIO()
    torch.save(state, buf)
    atomic_write(folder.file(POLICY_FILE), buf.getvalue())


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    from torchrl._utils import logger as torchrl_logger

    from uavrl.core.progress import progress_bar

    torchrl_logger.setLevel(logging.WARNING)
    s = build(job, folder)
    if resumed:
        restore(s)
    import yaml

    config = yaml.safe_load(folder.file(CONFIG_FILE).read_text()) or {}
    s.logger = make_loggers(
        job.loggers,
        folder.path,
        RunMeta(config, job.problem.name, job.phys.curve.name, f"amortized_{job.agent.name}", job.seed),
    )
    label = f"amortized {job.agent.name} {job.space.dist.name}/{job.phys.curve.name}" + (" blind" if job.blind else "")
    with (
        interrupt.deferred(),
        progress_bar(total=job.train.total_frames, initial=s.frames, unit="frame", desc=label) as bar,
    ):
        if not loop(s, bar):
            return 0
        s.save()
        final = answer_metrics(greedy(s.algo.actor, s.eval_env)["next"], "eval")
        s.evaluations += job.validation
        if s.history.last_frames("eval/reward") != s.frames:
            s.history.add(s.frames, final)
    save_policy(folder, policy_state(job, folder, s.algo.actor))
    result = {
        "kind": "amortized",
        "agent": job.agent.name,
        "family": job.phys.curve.name,
        "search": list(job.phys.space.names),
        "context": OmegaConf.to_container(OmegaConf.create(config.get("context", {}))),
        "blind": job.blind,
        "reward": job.reward,
        "seed": job.seed,
        "frames": s.frames,
        "evaluations": s.evaluations,
        "gradient_updates": s.updater.count,
        "train_seconds": round(s.seconds, 3),
        "validation": {"contexts": job.validation, **final},
    }
    folder.write_json("result.json", result)
    if job.figures:
        from uavrl.amortize.figures import plot_learning

        plot_learning(
            folder.file("learning_curve.png"),
            s.history.points,
            f"{label}: {s.updater.count} gradient updates, {s.frames} frames",
            job.train.total_frames,
            job.reward,
        )
    share = final.get("eval/feasible_share", 0.0)
    power = final.get("eval/power_w")
    words = f"mean feasible power {power:.2f} W" if power is not None else "no feasible answer"
    print(
        f"{label}: {s.frames} frames in {s.seconds:.0f} s; on {job.validation} validation contexts "
        f"{share:.0%} feasible, {words}; policy: {folder.file(POLICY_FILE)}"
    )
    return 0


def check_resumable(folder: RunFolder) -> None:
    ckpt = Checkpoint(folder.path, tracked=False)
    if ckpt.exists():
        ckpt.load()


MAY_CHANGE = ("train.total_frames", "train.checkpoint_every", "train.eval_every", "logger", "limits", "figures")
SECTIONS = (*SEARCH_SECTIONS, "agent", "logger", "train", "context")
