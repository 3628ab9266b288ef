"""The generic gradient step: every parameter group whose turn it is, value losses first.

Reads like the ``update()`` closure of TorchRL's ``sota-implementations/td3/td3.py``: the critic
group steps on every update, the actor group (and the target networks after it) on every
``policy_delay``-th; ``compile.enabled`` wraps the step in ``torch.compile`` after ``compile.warmup``
eager updates (as TorchRL's ``compile_with_warmup``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uavrl.agents.base import Algorithm
from uavrl.core.lazy import lazy_import
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)


@dataclass(frozen=True)
class CompileSettings(Settings):
    """``compile.*``: wrap the update step in ``torch.compile`` (measured by ``make bench``)."""

    section = "compile"

    enabled: bool = setting(False, doc="compile the update step with torch.compile")
    mode: str = setting("default", doc="torch.compile mode", choices=("default", "reduce-overhead", "max-autotune"))
    warmup: int = setting(
        1,
        doc="updates run eagerly before the compiled step takes over (lazy state such as "
        "Adam's is created outside the graph)",
        ge=0,
        le=1_000_000,
        integer=True,
    )


class Updater:
    """Adam per parameter group and the step that updates the groups in turn."""

    def __init__(self, algo: Algorithm, compile: CompileSettings | None = None) -> None:
        self.groups = algo.groups()
        self.optimizers = [torch.optim.Adam(g.params, lr=float(g.lr)) for g in self.groups]
        self.count = 0
        self.steps = {g.name: 0 for g in self.groups}
        self._compiled = None
        self.warmup = 0
        if compile is not None and compile.enabled:
            self._compiled = torch.compile(self._update, mode=compile.mode)
            self.warmup = compile.warmup

    def _update(self, batch: Any, active: tuple[bool, ...]) -> list[torch.Tensor]:
        losses = []
        for group, opt, on in zip(self.groups, self.optimizers, active):
            if not on:
                continue
            loss = group.loss(batch)
            loss.backward()
            opt.step()
            opt.zero_grad(set_to_none=True)
            if group.after is not None:
                group.after()
            losses.append(loss.detach())
        return losses

    def __call__(self, batch: Any) -> dict[str, torch.Tensor]:
        """One update; returns the losses of the groups that stepped."""
        self.count += 1
        active = tuple(self.count % g.every == 0 for g in self.groups)
        # TorchRL's compile_with_warmup does the same job but lives in torchrl._utils (private API) and
        # counts its calls in a closure: after a resume it would run compile.warmup eager steps again,
        # where this warm-up counts on ``count``, which the checkpoint restores
        step = self._compiled if self._compiled is not None and self.count > self.warmup else self._update
        losses = step(batch, active)
        names = [g.name for g, on in zip(self.groups, active) if on]
        for n in names:
            self.steps[n] += 1
        return dict(zip(names, losses))

    def state_dict(self) -> dict[str, Any]:
        return {"count": self.count, "steps": dict(self.steps), "optimizers": [o.state_dict() for o in self.optimizers]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.count = int(state["count"])
        self.steps = {k: int(v) for k, v in state["steps"].items()}
        for opt, s in zip(self.optimizers, state["optimizers"]):
            opt.load_state_dict(s)
