"""A trained amortised policy read back (``policy.pt``) and the ways a context gets its design.

:func:`load_policy` refuses, in one line, a path that holds no policy, a file of another format or
feature layout. :class:`Policy` rebuilds the training run's physics and actor from the file alone;
:meth:`Policy.answer` is the zero-shot answer (one forward pass), :meth:`Policy.search` a CMA-ES of a
given budget at the training resolution, from the box's centre or warm-started at a design (the
refinement), and :meth:`Policy.validate` scores designs at the report resolution (``coverage.*`` of the
training run) in the context's own scenario, as every result of the project is reported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf

from uavrl.amortize.context import FEATURES, KEYS, ContextSettings, describe
from uavrl.amortize.env import ContextEnv, problem_of
from uavrl.amortize.space import ContextSpace
from uavrl.amortize.train import POLICY_FORMAT, check_cap_problem, policy_path
from uavrl.configuration.config import settings
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import Physics, build_physics, build_problem
from uavrl.solvers.objective import Budget, BudgetSpent, Objective, search_spec
from uavrl.envs.env_settings import EnvSettings
from uavrl.problems import BestTracker, Candidate

REFINE_SIGMA = 0.03
"""CMA-ES's initial step (a fraction of the box) when warm-started at the policy's design: a local search."""


def load_policy(given: str | None, key: str = "policy") -> dict[str, Any]:
    """The state of a policy file, checked (one-line ConfigError naming ``key`` otherwise)."""
    path = policy_path(given, key)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 (any unreadable file is the same refusal)
        raise ConfigError(f"{key}={given}: {path} is not a readable policy file ({type(e).__name__})") from None
    if not isinstance(state, dict) or state.get("format") != POLICY_FORMAT:
        raise ConfigError(
            f"{key}={given}: {path} is not a policy of format {POLICY_FORMAT} (written by python -m uavrl.amortize)"
        )
    if list(state.get("features", [])) != list(FEATURES):
        raise ConfigError(
            f"{key}={given}: the policy sees features {state.get('features')}, this version "
            f"{list(FEATURES)}: retrain it"
        )
    return state


@dataclass
class Answer:
    """A design for a context and how long it took (s)."""

    params: list[float]
    seconds: float
    evaluations: int = 0


@dataclass
class Search:
    """A CMA-ES run of :meth:`Policy.search`: its answer, the candidates to validate and its ladder."""

    answer: Answer
    candidates: list[Candidate]
    ladder: dict[int, tuple[list[list[float]], float]]
    """Evaluations k -> the candidates the search stopped at k validates, and the seconds it had taken."""


class Policy:
    """A policy file made usable: the training run's physics, its distribution, the actor."""

    def __init__(self, state: dict[str, Any]) -> None:
        from uavrl.agents import ALGORITHMS, make_algorithm

        self.state = state
        cfg = OmegaConf.create(state["config"])
        self.cfg = cfg
        self.phys: Physics = build_physics(cfg)
        self.problem = build_problem(cfg)
        check_cap_problem(self.problem)
        self.dist = settings(ContextSettings, cfg.context, "context")
        self.space = ContextSpace(self.phys, self.dist)
        self.search_res = search_spec(self.phys, settings(EnvSettings, cfg.env, "env"))
        self.blind = bool(state.get("blind", False))
        agent = settings(ALGORITHMS[cfg.agent.name].Config, cfg.agent, "agent")
        self.env = ContextEnv(self.space, self.problem, self.search_res, 1, blind=self.blind)
        self.actor = make_algorithm(agent, self.env).actor
        self.actor.load_state_dict(state["actor"])
        self.actor.eval()

    @property
    def family(self) -> str:
        return str(self.state["family"])

    def check_context(self, ctx: torch.Tensor, extrapolate: bool, key: str = "") -> list[str]:
        """The quantities of ``ctx`` outside the trained distribution; a ConfigError unless ``extrapolate``."""
        out = self.dist.outside(ctx)
        if out and not extrapolate:
            raise ConfigError(
                f"{key}{describe(ctx)}: {'; '.join(out)} (the policy's context={self.dist.name}): "
                "allowed a scenario inside the trained distribution, or extrapolate=true"
            )
        return out

    def physics(self, ctx: torch.Tensor) -> Physics:
        return self.space.physics(ctx)

    def answer(self, ctx: torch.Tensor, phys: Physics | None = None) -> Answer:
        """The zero-shot design: one forward pass of the actor on the context's features."""
        from tensordict import TensorDict

        phys = phys or self.physics(ctx)
        start = time.perf_counter()
        with torch.no_grad():
            td = TensorDict({"observation": self.env.observe(ctx.reshape(1, -1))}, batch_size=[1])
            action = self.actor(td)["action"][0]
        params = self.space.design(phys, action)
        return Answer([float(v) for v in params[0]], time.perf_counter() - start)

    def search(
        self,
        ctx: torch.Tensor,
        budget: int,
        seed: int,
        start: list[float] | None = None,
        phys: Physics | None = None,
        keep: int = 2,
        ladder: tuple[int, ...] = (),
        sigma: float = REFINE_SIGMA,
    ) -> Search:
        """CMA-ES for ``budget`` evaluations at the training resolution (from the box's centre, or
        warm-started at design ``start`` with a step of ``sigma``, a fraction of the box): its best design, the
        candidates to validate (the ``keep`` best and the robust ones of :meth:`BestTracker.candidates`), and
        for each ``ladder`` count k <= budget the candidates of its first k evaluations (what the same search
        stopped at k validates) with the seconds it took."""
        from uavrl.optimizers import OPTIMIZERS, make_optimizer
        from uavrl.solvers.baseline import unit_objective

        phys = phys or self.physics(ctx)
        problem = problem_of(self.problem, float(ctx[KEYS.index("t_th")]))
        tracker = BestTracker(problem, keep=keep)
        budgeted = Budget(Objective(phys, problem, self.search_res, chunk=256), tracker, budget)
        seen: list[tuple[torch.Tensor, dict[str, torch.Tensor], float]] = []
        t0 = time.perf_counter()

        def logged(params: torch.Tensor) -> dict[str, torch.Tensor]:
            before = tracker.evaluations
            scores = budgeted(params)
            n = tracker.evaluations - before
            seen.append(
                (phys.space.project(params)[:n], {k: v[:n] for k, v in scores.items()}, time.perf_counter() - t0)
            )
            return scores

        f = unit_objective(logged, phys, problem)
        cls = OPTIMIZERS["cmaes"]
        config = cls.Config(name="cmaes", **({"start": "design", "sigma0": sigma} if start else {}))
        unit = None
        if start is not None:
            lo, hi = phys.space.box
            x = phys.space.restrict(torch.tensor([start], dtype=torch.float64))[0]
            unit = ((x - lo) / (hi - lo)).clamp(0.0, 1.0).numpy()
        try:
            make_optimizer(config, phys.space.dim, seed, start=unit).run(f)
        except BudgetSpent:
            pass
        seconds = time.perf_counter() - t0
        best = tracker.best
        params = list(best.params) if best is not None else list(start or [])
        steps: dict[int, tuple[list[list[float]], float]] = {}
        if seen:
            ends = np.cumsum([p.shape[0] for p, _, _ in seen])
            for k in (k for k in ladder if k <= int(ends[-1])):
                rung = BestTracker(problem, keep=keep)  # the same search stopped at k: what it would validate
                left = k
                for p_, sc, _ in seen:
                    if left <= 0:
                        break
                    rung.update(p_[:left], {n: v[:left] for n, v in sc.items()})
                    left -= p_.shape[0]
                batch = int(np.searchsorted(ends, k))  # the batch holding evaluation k: its end time
                steps[k] = ([list(c.params) for c in rung.candidates()], seen[batch][2])
        return Search(Answer([float(v) for v in params], seconds, tracker.evaluations), tracker.candidates(), steps)

    def validate(
        self, ctx: torch.Tensor, designs: list[list[float]], phys: Physics | None = None
    ) -> list[dict[str, Any]]:
        """Each design's record at the report resolution in the context's scenario (power W, worst T_max s,
        feasible under the context's cap), in the order given."""
        from uavrl.physics import evaluate_designs

        phys = phys or self.physics(ctx)
        problem = problem_of(self.problem, float(ctx[KEYS.index("t_th")]))
        params = torch.tensor(designs, dtype=torch.float64).reshape(-1, phys.curve.dim)
        ev = evaluate_designs(phys.curve, params, phys.energy, phys.coverage, phys.device, phys.flight)
        scores = problem.score(ev)
        out = []
        for i in range(params.shape[0]):
            rec = {
                "params": dict(zip(phys.curve.param_names, designs[i])),
                "avg_power_w": float(scores["avg_power_w"][i]),
                "tmax_worst_s": float(scores["tmax_worst_s"][i]),
                "feasible": bool(scores["feasible"][i]),
                "violations": float(scores["violations"][i]),
                "flight_outside_s": float(scores["flight_outside_s"][i]),
            }
            out.append(rec)
        return out

    def best_of(self, records: list[dict[str, Any]]) -> dict[str, Any]:
        """The best record under P4's order: feasible first, then the least power (else the least worst T_max)."""
        return min(
            records,
            key=lambda r: (
                not r["feasible"],
                r["avg_power_w"] if r["feasible"] else r["tmax_worst_s"],
                r["avg_power_w"],
            ),
        )

    def evaluate_command(self, ctx: torch.Tensor, params: dict[str, float]) -> str:
        """The ``python -m uavrl.evaluate`` command that scores this design in this context again (full precision)."""
        s = self.phys.scenario
        parts = [
            "python -m uavrl.evaluate",
            f"curve={self.family}",
            f"scenario.N={int(round(float(ctx[0])))}",
            f"scenario.gamma_db={float(ctx[1])!r}",
            f"scenario.rho={float(ctx[2])!r}",
            f"scenario.H={float(ctx[3])!r}",
            "problem=P4",
            f"problem.t_th={float(ctx[4])!r}",
        ]
        if s.gamma0_db != 70.0:
            parts.append(f"scenario.gamma0_db={s.gamma0_db!r}")
        parts += [f"curve.{k}={v!r}" for k, v in params.items()]
        box = self.physics(ctx).box  # the context's box: the configured one would not fit a smaller cell
        parts += [
            f"curve.box.{self.phys.curve.param_names[j]}=[{float(box[0, j])!r},{float(box[1, j])!r}]"
            for j in self.space.metres
        ]
        for k, v in self.phys.curve.choices.items():
            parts.append(f"curve.{k}={v}")
        return " ".join(parts)


def context_tensor(values: dict[str, float]) -> torch.Tensor:
    """A context row (5,) from its quantities by name (:data:`KEYS`)."""
    return torch.tensor([float(values[k]) for k in KEYS], dtype=torch.float64)


def unit_gap(power: float, best: float) -> float:
    """The relative gap in % of a feasible power to the best known (W over W)."""
    return 100.0 * (power - best) / best if np.isfinite(power) and best > 0 else float("inf")
