"""Train TD3 or DDPG on P1-P4: ``python -m uavrl.train problem=P4 curve=spiral``.

Reads like TorchRL's ``sota-implementations/td3/td3.py``: build the physics and the problem, then
the environment, agent, loss, collector, replay buffer and optimisers (``uavrl.agents``), and run
the collect / update loop. Writes into the run folder: ``config.yaml``, the logger's metrics,
``checkpoints/last.pt``, ``result.json``, ``learning_curve.png`` and the best design's maps and
paths. SIGINT / SIGTERM save a checkpoint and exit; ``resume=<run folder>`` continues it.
"""

from __future__ import annotations

import json
import math
import shutil
import signal
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from uavrl.agents import (LOGGERS, check_agent, make_agent, make_collector, make_environment, make_loss_module,
                          make_optimizers, make_replay_buffer)
from uavrl.config import Physics, build_physics, check_keys, compose
from uavrl.errors import ConfigError, check_choice, check_range
from uavrl.physics import Evaluation, evaluate_designs
from uavrl.problems import Problem, make_problem

TRAIN_KEYS = {"name", "total_frames", "frames_per_batch", "init_random_frames", "updates_per_batch", "checkpoint_every",
              "eval_every"}
TOP_KEYS = {"scenario", "curve", "energy", "coverage", "env", "problem", "agent", "logger", "train", "seed",
            "device", "resume"}


@dataclass
class Progress:
    """Counters and the best designs so far (at the training resolution); saved in checkpoints."""

    frames: int = 0
    iteration: int = 0
    updates: int = 0
    evaluations: int = 0
    wall_s: float = 0.0
    best_objective: float = math.inf
    best_params: list[float] = field(default_factory=list)
    best_feasible_objective: float = math.inf
    best_feasible_params: list[float] = field(default_factory=list)
    best_tmax_s: float = math.inf
    curve: list[tuple[int, float, float]] = field(default_factory=list)  # (frames, batch mean, best)


def build(cfg: DictConfig) -> tuple[Physics, Problem]:
    """Validate the whole config (one-line ConfigError on the first problem) and build the physics."""
    check_keys(cfg, "", TOP_KEYS)
    phys = build_physics(cfg)
    p = dict(cfg.problem)
    name = p.pop("name")
    problem = make_problem(name, **p)
    check_agent(cfg)
    check_choice("logger.name", cfg.logger.name, LOGGERS)
    check_keys(cfg.train, "train.", TRAIN_KEYS)
    t = cfg.train
    check_range("train.total_frames", t.total_frames, low=1, integer=True)
    check_range("train.frames_per_batch", t.frames_per_batch, low=1, integer=True)
    check_range("train.init_random_frames", t.init_random_frames, low=0, integer=True)
    check_range("train.updates_per_batch", t.updates_per_batch, low=0, integer=True)
    check_range("train.checkpoint_every", t.checkpoint_every, low=1, integer=True)
    check_range("train.eval_every", t.eval_every, low=1, integer=True)
    check_range("seed", cfg.seed, low=0, integer=True)
    make_environment(phys, problem, cfg, batch=1)  # validates env.* and curve.box
    if int(t.frames_per_batch) % int(cfg.env.batch_size):
        raise ConfigError(f"train.frames_per_batch={t.frames_per_batch} must be a multiple of "
                          f"env.batch_size={cfg.env.batch_size}")
    return phys, problem


class Stop:
    """Turns SIGINT / SIGTERM into a flag the loop checks, so it can checkpoint and leave cleanly."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old = {s: signal.signal(s, self._set) for s in (signal.SIGINT, signal.SIGTERM)}

    def _set(self, signum: int, frame: object) -> None:
        self.signum = signum

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def make_logger(cfg: DictConfig, run_dir: Path):
    """TorchRL logger from ``conf/logger/``: csv (default), wandb (offline unless set) or none."""
    from torchrl.record.loggers import get_logger

    name = cfg.logger.name
    if name == "none":
        return None
    if name == "wandb":
        import os

        os.environ.setdefault("WANDB_MODE", str(cfg.logger.get("mode", "offline")))
        return get_logger("wandb", logger_name=str(run_dir), experiment_name="metrics",
                          wandb_kwargs={"project": cfg.logger.get("project", "uavrl"), "dir": str(run_dir)})
    return get_logger("csv", logger_name=str(run_dir), experiment_name="metrics")


def truncate_csv_logs(run_dir: Path, step: int) -> None:
    """Drop metric rows logged after ``step`` (they were not checkpointed), so none repeat on resume."""
    for f in (run_dir / "metrics" / "scalars").rglob("*.csv"):
        rows = [r for r in f.read_text().splitlines() if r and int(float(r.split(",")[0])) <= step]
        f.write_text("".join(r + "\n" for r in rows))


def save_checkpoint(path: Path, loss, opts, rb, env, prog: Progress) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save({"loss": loss.state_dict(), "opt_actor": opts[0].state_dict(), "opt_critic": opts[1].state_dict(),
                "rb": rb.state_dict(), "progress": asdict(prog), "torch_rng": torch.get_rng_state(),
                "env_rng": env.rng.get_state()}, tmp)
    tmp.replace(path)


def report(phys: Physics, problem: Problem, params: list[float]) -> tuple[dict, Evaluation]:
    """Full evaluation of one design at the report resolution (``coverage.*``): summary and maps."""
    ev = evaluate_designs(phys.curve, torch.tensor([params], dtype=torch.float64), phys.energy, phys.coverage,
                          phys.device)
    out = ev.summary(0)
    out["objective"] = float(problem.objective(ev)[0])
    out["feasible"] = bool(problem.feasible(ev)[0])
    return out, ev


def greedy_episode(agent, env) -> tuple[list[float], float, float]:
    """One deterministic episode of the actor from the configured start (env batch [1]).

    Returns the final design, the mean reward and the final objective.
    """
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(env.n_steps, agent.actor)
    nxt = td["next"]
    return [float(x) for x in nxt["params"][0, -1]], float(nxt["reward"].mean()), float(nxt["objective"][0, -1])


def run(cfg: DictConfig, run_dir: Path) -> int:
    """The training job; returns the exit status (0 done, 130/143 interrupted and checkpointed)."""
    phys, problem = build(cfg)
    seed = int(cfg.seed)
    torch.manual_seed(seed)
    env = make_environment(phys, problem, cfg, seed=seed)
    agent = make_agent(env, cfg)
    loss, updater = make_loss_module(agent, env, cfg)
    opts = make_optimizers(loss, cfg)
    rb = make_replay_buffer(cfg, phys.device)
    prog = Progress()
    ckpt = run_dir / "checkpoints" / "last.pt"
    if ckpt.is_file():  # resume
        state = torch.load(ckpt, weights_only=False)
        loss.load_state_dict(state["loss"])
        opts[0].load_state_dict(state["opt_actor"])
        opts[1].load_state_dict(state["opt_critic"])
        rb.load_state_dict(state["rb"])
        prog = Progress(**state["progress"])
        torch.set_rng_state(state["torch_rng"])
        env.rng.set_state(state["env_rng"])
        truncate_csv_logs(run_dir, prog.frames)
    t = cfg.train
    total = int(t.total_frames)
    logger = make_logger(cfg, run_dir)
    eval_env = make_environment(phys, problem, cfg, batch=1, seed=seed, start="fixed")
    stop = Stop()
    t_start = time.perf_counter() - prog.wall_s
    pbar = tqdm(total=total, initial=prog.frames, desc=f"{problem.name}/{phys.curve.name}/{cfg.agent.name}",
                unit="eval", file=sys.stderr)
    remaining = total - prog.frames
    if remaining > 0:
        collector = make_collector(env, agent, cfg, total_frames=remaining,
                                   init_random_frames=max(0, int(t.init_random_frames) - prog.frames))
        policy_delay = int(cfg.agent.get("policy_delay", 1))
        evals_before, env_evals0 = prog.evaluations, env.evaluations
        try:
            for data in collector:
                t_iter = time.perf_counter()
                prog.iteration += 1
                prog.frames += data.numel()
                rb.extend(data.reshape(-1))
                nxt = data["next"]
                obj = nxt["objective"].reshape(-1)
                par = nxt["params"].reshape(-1, 2)
                tmx = nxt["tmax_worst_s"].reshape(-1)
                i = int(obj.argmin())
                if float(obj[i]) < prog.best_objective or not prog.best_params:
                    prog.best_objective, prog.best_params = float(obj[i]), [float(x) for x in par[i]]
                ok = tmx <= problem.t_th + 1e-9
                if problem.kind == "energy_outage" and bool(ok.any()):
                    masked = torch.where(ok, obj, torch.full_like(obj, math.inf))
                    j = int(masked.argmin())
                    if float(masked[j]) < prog.best_feasible_objective:
                        prog.best_feasible_objective = float(masked[j])
                        prog.best_feasible_params = [float(x) for x in par[j]]
                prog.best_tmax_s = min(prog.best_tmax_s, float(tmx.min()))
                metrics = {"train/reward": float(nxt["reward"].mean()), "train/objective_mean": float(obj.mean()),
                           "train/objective_best": prog.best_objective, "train/tmax_worst_min_s": float(tmx.min()),
                           "design/best_" + phys.curve.param_names[0]: prog.best_params[0],
                           "design/best_" + phys.curve.param_names[1]: prog.best_params[1]}
                t_upd = time.perf_counter()
                if prog.frames >= int(t.init_random_frames) and len(rb) >= int(cfg.agent.batch_size):
                    for _ in range(int(t.updates_per_batch)):
                        sample = rb.sample()
                        out = loss(sample)
                        q_key = "loss_qvalue" if "loss_qvalue" in out.keys() else "loss_value"
                        update_actor = prog.updates % policy_delay == 0
                        for o in opts:
                            o.zero_grad()
                        (out[q_key] + out["loss_actor"] if update_actor else out[q_key]).backward()
                        opts[1].step()
                        if update_actor:
                            opts[0].step()
                            updater.step()
                        prog.updates += 1
                    metrics["loss/critic"] = float(out[q_key].detach())
                    metrics["loss/actor"] = float(out["loss_actor"].detach())
                metrics["time/update_s"] = time.perf_counter() - t_upd
                if prog.iteration % int(t.eval_every) == 0:
                    _, metrics["eval/reward"], metrics["eval/objective"] = greedy_episode(agent, eval_env)
                metrics["time/iteration_s"] = time.perf_counter() - t_iter
                prog.evaluations = evals_before + env.evaluations - env_evals0
                prog.curve.append((prog.frames, float(obj.mean()), prog.best_objective))
                if logger is not None:
                    for k, v in metrics.items():
                        logger.log_scalar(k, v, step=prog.frames)
                pbar.update(data.numel())
                pbar.set_postfix_str(f"best {prog.best_objective:.4g} {problem.unit}")
                prog.wall_s = time.perf_counter() - t_start
                if prog.iteration % int(t.checkpoint_every) == 0 or stop.signum is not None:
                    save_checkpoint(ckpt, loss, opts, rb, env, prog)
                if stop.signum is not None:
                    break
        finally:
            collector.shutdown()
            pbar.close()
            stop.restore()
        if stop.signum is not None:
            print(f"interrupted by signal {stop.signum}: checkpoint saved in {ckpt}; continue with "
                  f"python -m uavrl.train resume={run_dir}", file=sys.stderr)
            return 128 + stop.signum
    prog.wall_s = time.perf_counter() - t_start
    save_checkpoint(ckpt, loss, opts, rb, env, prog)
    write_result(cfg, run_dir, phys, problem, greedy_episode(agent, eval_env)[0], prog)
    return 0


def write_result(cfg: DictConfig, run_dir: Path, phys: Physics, problem: Problem, greedy_params: list[float],
                 prog: Progress) -> None:
    """result.json, the learning curve and the best design's figures."""
    from uavrl.plots import plot_learning_curve, plot_maps, plot_paths

    feasible_seen = problem.kind != "energy_outage" or bool(prog.best_feasible_params)
    best_params = prog.best_feasible_params if problem.kind == "energy_outage" and feasible_seen else prog.best_params
    best, ev = report(phys, problem, best_params)
    greedy = report(phys, problem, greedy_params)[0]
    result = {
        "problem": problem.name, "curve": phys.curve.name, "agent": cfg.agent.name, "seed": int(cfg.seed),
        "objective_unit": problem.unit,
        "best": best,
        "greedy_final": greedy,
        # the same design's objective where it was found: at the training resolution (env.*),
        # the resolution uavrl.scan uses, so the two compare like with like
        "best_training_objective": (prog.best_feasible_objective if problem.kind == "energy_outage" and feasible_seen
                                    else prog.best_objective),
        "feasible": bool(feasible_seen and best["feasible"]),
        "best_tmax_worst_s_reached": prog.best_tmax_s,
        "evaluations": prog.evaluations,
        "frames": prog.frames,
        "gradient_updates": prog.updates,
        "wall_time_s": prog.wall_s,
        "training_resolution": {"grid_n": int(cfg.env.grid_n), "dt_s": float(cfg.env.dt)},
        "report_resolution": {"grid_n": phys.coverage.grid_n, "dt_s": phys.coverage.dt},
    }
    if problem.kind == "energy_outage":
        result["t_th_s"] = problem.t_th
    (run_dir / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    plot_learning_curve(run_dir / "learning_curve.png", prog.curve, f"{problem.name} objective [{problem.unit}]")
    grid = ev.cov.as_grid
    plot_maps(run_dir / "best_maps.png", phys.curve, ev.params[0].numpy(), grid(ev.cov.pc)[0].numpy(),
              grid(ev.cov.tmax)[0].numpy())
    plot_paths(run_dir / "best_paths.png", phys.curve, ev.params[0].numpy())
    print(json.dumps(result))


def _overrides_for_check(argv: list[str]) -> list[list[str]]:
    """Override lists to validate before Hydra starts: a sweep ``k=a,b`` is checked value by value."""
    plain = [a for a in argv if not a.startswith("-") and not a.startswith("hydra")]
    lists = [[a for a in plain if "," not in a.split("=", 1)[-1] or a.split("=", 1)[-1].startswith("[")]]
    for a in plain:
        key, _, val = a.partition("=")
        if "," in val and not val.startswith("["):
            for v in val.split(","):
                lists.append([*lists[0], f"{key}={v}"])
    return lists


def _fail(msg: str) -> None:
    print(f"uavrl.train: error: {msg}", file=sys.stderr)
    sys.exit(2)


def main() -> None:
    """Entry point: validate first (exit 2, one line, nothing written), then run through Hydra."""
    argv = sys.argv[1:]
    try:
        for overrides in _overrides_for_check(argv):
            cfg = compose("train", overrides)
            if cfg.resume is not None:
                if not (Path(str(cfg.resume)) / "checkpoints" / "last.pt").is_file():
                    raise ConfigError(f"resume={cfg.resume!s}: no checkpoints/last.pt in that folder")
                cfg = OmegaConf.load(Path(str(cfg.resume)) / "config.yaml")
            build(cfg)
    except ConfigError as exc:
        _fail(str(exc))
    hydra_main()


def _hydra_entry(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    hydra_dir = Path(HydraConfig.get().runtime.output_dir)
    if cfg.resume is not None:  # continue in the resumed folder; drop the one Hydra just made
        run_dir = Path(str(cfg.resume))
        cfg = OmegaConf.load(run_dir / "config.yaml")
        if hydra_dir.resolve() != run_dir.resolve():
            shutil.rmtree(hydra_dir, ignore_errors=True)
    else:
        run_dir = hydra_dir
        OmegaConf.set_struct(cfg, False)
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    try:
        code = run(cfg, run_dir)
    except ConfigError as exc:
        shutil.rmtree(hydra_dir, ignore_errors=True)
        _fail(str(exc))
    if code:
        sys.exit(code)


def hydra_main() -> None:
    import hydra

    hydra.main(config_path="../conf", config_name="train", version_base=None)(_hydra_entry)()


if __name__ == "__main__":
    main()
