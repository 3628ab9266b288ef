"""The pieces ``uavrl.train`` composes: its settings, the budget, the replay buffer, checkpoints,
evaluation bookkeeping from the collected data, the greedy episode and the history of the metrics
``learning_curve.png`` draws.

Kept apart from the loop (:mod:`uavrl.solvers.training`: build, restore, loop, finish) so that it reads
top to bottom like TorchRL's ``sota-implementations/td3/td3.py``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.problems import BestTracker
from uavrl.shell.runs import atomic_write
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)


@dataclass(frozen=True)
class TrainSettings(Settings):
    """``train.*``: the budget and the rhythm of the training loop."""

    section = "train"

    name: str = setting("default", doc="the preset's name")
    total_frames: int = setting(
        20_032,
        doc="environment steps x designs to collect, a multiple of frames_per_batch (whole collector batches)",
        ge=1,
        le=10**10,
        integer=True,
    )
    budget: int = setting(
        0,
        doc="if > 0: objective evaluations in all (steps, resets and greedy episodes); total_frames is lowered to fit",
        ge=0,
        le=10**10,
        integer=True,
    )
    frames_per_batch: int = setting(64, doc="frames collected between gradient phases", ge=1, le=10**7, integer=True)
    init_random_frames: int = setting(1024, doc="uniformly random actions first", ge=0, integer=True)
    updates_per_batch: int = setting(
        16, doc="gradient updates per collected batch (0: no learning)", ge=0, le=100_000, integer=True
    )
    checkpoint_every: int = setting(20, doc="collector iterations between checkpoints", ge=1, integer=True)
    eval_every: int = setting(20, doc="iterations between greedy-policy episodes (eval/* metrics)", ge=1, integer=True)
    validate: int = setting(
        4, doc="best distinct designs re-evaluated at the report resolution", ge=1, le=1000, integer=True
    )
    torch_threads: int = setting(
        1,
        doc="torch threads of the training process (the networks are small: one "
        "thread is fastest, and never oversubscribes the cores); the coverage "
        "kernel has its own (coverage.threads)",
        ge=1,
        le=1024,
        integer=True,
    )


def check_whole_batches(total: int, frames_per_batch: int) -> None:
    """Refuse a ``train.total_frames`` that is not a whole number of collector batches: TorchRL's
    collector gathers whole batches and would run past it to the next multiple."""
    if total % frames_per_batch == 0:
        return
    below = total // frames_per_batch * frames_per_batch
    above = below + frames_per_batch
    near = f"{above} or {below}" if below else f"{above}"
    raise ConfigError(
        f"train.total_frames={total} is not a multiple of train.frames_per_batch={frames_per_batch} "
        f"(the collector gathers whole batches): use train.total_frames={near}",
        (("train.total_frames", str(above)),),
    )


def evaluations_after(batches: int, frames_per_batch: int, envs: int, n_steps: int, eval_every: int) -> int:
    """Objective evaluations of a run of ``batches`` collector batches: every frame, the resets
    (one per design at the start and after each finished episode) and the greedy episodes (one
    every ``eval_every`` batches and one at the end, each a reset and ``n_steps`` steps)."""
    steps = batches * frames_per_batch // envs
    resets = envs * (1 + steps // n_steps)
    greedy = (batches // eval_every + 1) * (n_steps + 1)
    return batches * frames_per_batch + resets + greedy


def frames_within(budget: int, frames_per_batch: int, envs: int, n_steps: int, eval_every: int, cap: int) -> int:
    """The most frames (a whole number of batches, at most ``cap``) whose run stays within ``budget``."""
    best = 0
    for k in range(1, cap // frames_per_batch + 1):
        if evaluations_after(k, frames_per_batch, envs, n_steps, eval_every) > budget:
            break
        best = k
    if best == 0:
        need = evaluations_after(1, frames_per_batch, envs, n_steps, eval_every)
        raise ConfigError(
            f"train.budget={budget} is less than one collector batch costs ({need} evaluations with "
            f"train.frames_per_batch={frames_per_batch}, env.batch_size={envs}, env.n_steps={n_steps})"
        )
    return best * frames_per_batch


def frame_bytes(dim: int, score_keys: int) -> int:
    """Bytes of one stored transition (root and next: observation, params, scores; action, reward, flags)."""
    return 2 * (4 * dim + 8 * dim + 8 * (score_keys + 3)) + 4 * dim + 64


# ---- replay buffer ------------------------------------------------------------------------------
def make_replay_buffer(capacity: int, batch_size: int, device: Any) -> Any:
    """TorchRL's TensorDictReplayBuffer on a LazyTensorStorage of ``capacity`` transitions."""
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    return TensorDictReplayBuffer(storage=LazyTensorStorage(capacity, device=device), batch_size=batch_size)


def buffer_state(rb: Any) -> dict[str, Any]:
    """The stored transitions only (not the empty slots), oldest first, as plain tensors."""
    n = len(rb)
    if n == 0:
        return {"data": None}
    # from TorchRL's public counters: the buffer's round-robin writer (only ever extended here) has
    # written ``rb.write_count`` transitions in all; once that passes the ``n`` it holds it has
    # wrapped, and the next slot it writes (the writer's cursor), which holds the oldest, is
    # write_count mod n
    written = int(rb.write_count)
    full = written > n
    order = (torch.arange(n) + written % n) % n if full else torch.arange(n)
    data = rb[:n][order].exclude("index")
    return {"data": data.to_dict()}


def load_buffer(rb: Any, state: dict[str, Any]) -> None:
    from tensordict import TensorDict

    if state.get("data") is not None:
        first = next(iter(_leaves(state["data"])))
        rb.extend(TensorDict.from_dict(state["data"], batch_size=[first.shape[0]]))


def _leaves(d: dict[str, Any]) -> Any:
    for v in d.values():
        if isinstance(v, dict):
            yield from _leaves(v)
        else:
            yield v


# ---- checkpoints --------------------------------------------------------------------------------
class Checkpoint:
    """``checkpoints/last.pt`` of a run: written atomically, read back with a one-line error."""

    def __init__(self, run_dir: Path, tracked: bool = True) -> None:
        self.path = Path(run_dir) / "checkpoints" / "last.pt"
        self.tracked = tracked
        """Whether the run tracks its designs (``tracker``, whose count bounds the frames); else ``progress``
        counts the evaluations itself (an amortised run)."""

    def exists(self) -> bool:
        return self.path.is_file()

    def save(self, state: dict[str, Any]) -> None:
        import io

        buf = io.BytesIO()
        torch.save(state, buf)
        atomic_write(self.path, buf.getvalue())

    def load(self) -> dict[str, Any]:
        rel = os.path.join("checkpoints", "last.pt")
        try:
            state = torch.load(self.path, map_location="cpu", weights_only=True)
        except Exception as e:  # noqa: BLE001 (truncated, empty, garbage: torch raises many kinds)
            reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ConfigError(
                f"{rel} of {self.path.parent.parent} is unreadable ({reason[:160]}); delete it to "
                "restart the run from its beginning"
            ) from None
        needed = {"algorithm", "updater", "buffer", "progress", "torch_rng"} | ({"tracker"} if self.tracked else set())
        if not isinstance(state, dict) or not needed <= set(state):
            raise ConfigError(
                f"{rel} of {self.path.parent.parent} is not a uavrl checkpoint (missing "
                f"{sorted(needed - set(state) if isinstance(state, dict) else needed)}); delete it to "
                "restart the run from its beginning"
            )
        wrong = _progress_error(state, self.tracked)
        if wrong:
            raise ConfigError(
                f"{rel} of {self.path.parent.parent} does not hold the run it claims ({wrong}): it was "
                "changed after it was written; delete it to restart the run from its beginning"
            )
        return state


def _progress_error(state: dict[str, Any], tracked: bool = True) -> str:
    """What is impossible about a checkpoint's progress ("" if nothing): frames and iterations are
    counts, an iteration collects at least one frame and every frame evaluates at least one design
    (the tracker's count, or the progress's own where the run has no tracker)."""
    progress = state.get("progress")
    counter = state.get("tracker") if tracked else progress
    if not isinstance(progress, dict) or not isinstance(counter, dict):
        return "progress or tracker is not a mapping"
    where = "tracker" if tracked else "progress"
    counts = {
        "progress.frames": progress.get("frames"),
        "progress.iteration": progress.get("iteration"),
        f"{where}.evaluations": counter.get("evaluations"),
    }
    for key, value in counts.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or value != value
            or value < 0
            or float(value) != int(value)
        ):
            return f"{key}={value!r} is not a count"
    frames, iteration, evaluations = (int(v) for v in counts.values())
    if iteration > frames:
        return f"progress.iteration={iteration} > progress.frames={frames}"
    if frames > evaluations:
        return f"progress.frames={frames} > {where}.evaluations={evaluations}, the designs it evaluated"
    return ""


# ---- bookkeeping from the collected data --------------------------------------------------------
def track(tracker: BestTracker, data: Any, score_keys: tuple[str, ...]) -> None:
    """Record every design evaluated in a collected batch, in the order it was evaluated: at each
    time step, the reset states (``step_count == 0``: the environment evaluated them when it reset)
    first, then the states the step reached."""
    data = data.reshape(-1, data.shape[-1]) if data.ndim > 1 else data.unsqueeze(0)
    for t in range(data.shape[-1]):
        root = data[:, t]
        fresh = root["step_count"].reshape(-1) == 0
        if bool(fresh.any()):
            tracker.update(root["params"][fresh], {k: root[k][fresh].reshape(-1) for k in score_keys})
        nxt = root["next"]
        tracker.update(nxt["params"], {k: nxt[k].reshape(-1) for k in score_keys})


def greedy_episode(actor: Any, env: Any, n_steps: int) -> Any:
    """One deterministic episode of the actor from the configured start (the eval environment)."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return env.rollout(n_steps, actor, break_when_any_done=False)


def episode_metrics(episode: Any) -> dict[str, float]:
    """A greedy episode's ``eval/reward`` (its summed reward), ``eval/objective`` (its final design's,
    in the problem's unit) and ``eval/feasible`` (1: that design is feasible, 0: not)."""
    return {
        "eval/reward": float(episode["next", "reward"].sum()),
        "eval/objective": float(episode["next", "objective"][..., -1, 0]),
        "eval/feasible": float(episode["next", "feasible"][..., -1, 0]),
    }


# ---- the history learning_curve.png draws ----------------------------------------------------------
HISTORY_KEYS = ("train/episode_reward", "train/best_feasible", "train/feasible_share", "eval/", "loss/")
"""The metrics (names, or prefixes ending in ``/``) :class:`History` keeps for ``learning_curve.png``."""


@dataclass
class History:
    """The training metrics ``learning_curve.png`` draws (:data:`HISTORY_KEYS`), each as (frames,
    value) points, kept in memory whatever logger the run chose and saved in the checkpoint (a resume
    draws the whole run)."""

    points: dict[str, list[tuple[int, float]]] = field(default_factory=dict)

    def add(self, frames: int, metrics: dict[str, float]) -> None:
        """Keep the metrics of :data:`HISTORY_KEYS` measured after ``frames`` frames."""
        for name, value in metrics.items():
            if any(name == k or (k.endswith("/") and name.startswith(k)) for k in HISTORY_KEYS):
                self.points.setdefault(name, []).append((int(frames), float(value)))

    def last_frames(self, name: str) -> int | None:
        """Frames of the last point of ``name`` (None: none)."""
        pts = self.points.get(name)
        return pts[-1][0] if pts else None

    def state_dict(self) -> dict[str, Any]:
        return {"points": {k: [list(p) for p in v] for k, v in self.points.items()}}

    def load_state_dict(self, state: dict[str, Any] | None) -> None:
        """Points of a checkpoint (one written before the history was kept: none)."""
        self.points = {
            k: [(int(f), float(v)) for f, v in pts] for k, pts in ((state or {}).get("points") or {}).items()
        }


@dataclass
class Learning:
    """What a training run holds while it runs, whatever its environment: the prepared job, its folder, the training
    and evaluation environments, the agent, its update step, the replay buffer, the checkpoint, the logger,
    the progress counters and the history ``learning_curve.png`` draws (whatever the logger)."""

    job: Any
    folder: Any
    env: Any
    eval_env: Any
    algo: Any
    updater: Any
    rb: Any
    ckpt: Checkpoint
    logger: Any = None
    frames: int = 0
    iteration: int = 0
    history: History = field(default_factory=History)

    def save(self) -> None:
        """Checkpoint everything a resume needs (:func:`learner_state` and the run's own)."""
        raise NotImplementedError

    def safe_point(self, every: int) -> bool:
        """The end of a collector iteration: checkpoint every ``every`` iterations and at once on SIGINT /
        SIGTERM; True when the run must stop (interrupted, its checkpoint saved)."""
        from uavrl.core import interrupt

        interrupt.pause_point("iteration")
        if self.iteration % every == 0 or interrupt.requested():
            self.save()
        return bool(interrupt.requested())


def learner_state(
    algo: Any, updater: Any, rb: Any, history: History, progress: dict[str, Any], **extra: Any
) -> dict[str, Any]:
    """What a training checkpoint holds of its learner: networks and schedules, optimisers, the replay buffer,
    the drawn history, the progress counters, torch's RNG (and ``extra`` of the caller's, e.g. its tracker)."""
    return {
        "algorithm": algo.state_dict(),
        "updater": updater.state_dict(),
        "buffer": buffer_state(rb),
        "history": history.state_dict(),
        "progress": progress,
        "torch_rng": torch.get_rng_state(),
        **extra,
    }


def load_learner(state: dict[str, Any], algo: Any, updater: Any, rb: Any, history: History) -> dict[str, Any]:
    """Put a :func:`learner_state` back; returns its progress counters."""
    algo.load_state_dict(state["algorithm"])
    updater.load_state_dict(state["updater"])
    load_buffer(rb, state["buffer"])
    history.load_state_dict(state.get("history"))
    torch.set_rng_state(state["torch_rng"])
    return state["progress"]
