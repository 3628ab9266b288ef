"""One family's designs across contexts: a per-context :class:`~uavrl.configuration.experiment.Physics` and the map
from a policy's action to a design.

The family, its options and ``curve.search`` come from the composed config (built for Table 1's cell);
each context gets the same family for its own scenario (:func:`~uavrl.amortize.context.scenario_of`),
with every length in metres (a parameter in m: its box and its value in ``curve.*``) scaled by
rho / rho_config, so that an action means the same shape in every cell: the oval's a = 0.6 rho whatever
rho is. The action space is the searched parameters normalised to [-1, 1] over that box, the same size
for every N; a family whose design depends on N (a per-UAV schedule, the Fourier family's per-UAV
centres) is refused.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uavrl.amortize.context import ContextSettings, scenario_of
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import Physics, SearchSpace, check_searchable
from uavrl.core.lazy import lazy_import
from uavrl.physics import make_curve

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


@dataclass
class ContextSpace:
    """The family of ``base`` (its curve, options, searched parameters) in any context of ``dist``."""

    base: Physics
    dist: ContextSettings

    def __post_init__(self) -> None:
        curve = self.base.curve
        if curve.per_uav:
            raise ConfigError(
                f"curve.per_uav=[{','.join(curve.per_uav)}] gives every UAV its own parameters, so the "
                "design (and a policy's action) would change size with N: allowed curve.per_uav=[]"
            )
        check_searchable(self.base)
        lo_n, hi_n = int(round(self.dist.N[0] + 0.4999)), int(self.dist.N[1])
        dims = {n: self._curve(dataclasses.replace(self.base.scenario, N=n)).dim for n in (lo_n, hi_n)}
        if len(set(dims.values())) > 1:
            raise ConfigError(
                f"curve={curve.name} has {dims[lo_n]} parameters at N={lo_n} and {dims[hi_n]} at "
                f"N={hi_n}: a policy needs one design size for every context (allowed: a family "
                "whose parameters do not depend on N, e.g. curve=oval or curve=formation)"
            )
        self.metres = [j for j, p in enumerate(curve.params) if p.unit == "m"]
        self.index = list(self.base.space.index)

    @property
    def dim(self) -> int:
        """S: the searched parameters, the size of an action."""
        return len(self.index)

    def _curve(self, scenario: object) -> object:
        c = self.base.curve
        return make_curve(c.name, scenario, **c.choices, **c.settings)

    def physics(self, ctx: Tensor) -> Physics:
        """The physics of one context (5,): its scenario, the family, the design and box with every
        length scaled by rho / rho_config (clamped to what the family accepts in that cell)."""
        b = self.base
        scenario = scenario_of(b.scenario, ctx)
        curve = self._curve(scenario)
        scale = scenario.rho / b.scenario.rho
        design, box = b.design.clone(), b.box.clone()
        design[:, self.metres] *= scale
        box[:, self.metres] *= scale
        for j in self.metres:  # a bound the family ties to rho ("high": "rho") stays the cell's
            if curve.params[j].high == "rho":
                box[1, j] = min(float(box[1, j]), scenario.rho)
                design[0, j] = min(float(design[0, j]), scenario.rho)
        space = SearchSpace(curve, design, box, tuple(self.index))
        return dataclasses.replace(b, scenario=scenario, curve=curve, design=design, box=box, space=space)

    def design(self, phys: Physics, action: Tensor) -> Tensor:
        """The design (1, D) of an action (S,) in [-1, 1] in the context of ``phys``, projected onto the family."""
        lo, hi = phys.space.box
        a = torch.as_tensor(action, dtype=torch.float64).reshape(-1).clamp(-1.0, 1.0)
        return phys.space.project(phys.space.expand(lo + (a + 1.0) / 2.0 * (hi - lo)))

    def action(self, phys: Physics, params: Tensor) -> Tensor:
        """The action (S,) that gives design ``params`` (1, D) in the context of ``phys`` (inverse of :meth:`design`)."""
        lo, hi = phys.space.box
        x = phys.space.restrict(params)[0]
        return (2.0 * (x - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
