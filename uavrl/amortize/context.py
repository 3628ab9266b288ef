"""``context.*``: the distribution of scenarios one amortised policy is trained across.

A *context* is one planning question: N UAVs, an SNR threshold gamma (dB), a cell radius rho (m),
an altitude H (m) and a cap T_th (s) on every point's longest outage (problem P4: the least average
power with T_max <= T_th everywhere), every UAV on its own channel (the paper's orthogonal case; the
channel count is N). A :class:`ContextSettings` declares a range per quantity, sampled uniformly
(N uniformly over the integers of its range; the cap exactly 0, a hole-free cell, with probability
``zero_cap_share``, whatever its range). The policy sees each context as :func:`features`: every quantity normalised to
[-1, 1] over its range, and two derived ones that carry the geometry, the coverage radius over the
cell radius R / rho (R = sqrt(gamma0 / gamma - H^2), eq. 10) and the covered share N R^2 / rho^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from uavrl.core.errors import ConfigError, show
from uavrl.core.lazy import lazy_import
from uavrl.physics.scenario import Scenario
from uavrl.core.settings import Settings, rule_of, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

KEYS = ("N", "gamma_db", "rho", "H", "t_th")
"""The quantities of a context, in the order of a context row (N, dB, m, m, s)."""
UNITS = {"N": "UAVs", "gamma_db": "dB", "rho": "m", "H": "m", "t_th": "s"}
MAX_CAP_S = 1e6
"""The largest cap a context may set, in s (far beyond any coverage window)."""
FEATURES = (*KEYS, "reach", "covered")
"""What the policy sees of a context: the five quantities normalised, R / rho and N R^2 / rho^2 normalised."""


def _range_setting(default: tuple[float, float], doc: str, unit: str) -> object:
    return setting(default_factory=lambda: default, doc=f"{doc}: [low, high] (low = high: one value)", unit=unit)


@dataclass(frozen=True)
class ContextSettings(Settings):
    """The declared distribution of contexts (``conf/context/*.yaml``)."""

    section = "context"

    name: str = setting("default", doc="the distribution's name (its file in conf/context/)")
    N: tuple[float, ...] = _range_setting((3, 10), "number of UAVs (integers)", "UAVs")
    gamma_db: tuple[float, ...] = _range_setting((0.1, 6.0), "SNR threshold", "dB")
    rho: tuple[float, ...] = _range_setting((2000.0, 6000.0), "cell radius", "m")
    H: tuple[float, ...] = _range_setting((50.0, 300.0), "UAV altitude", "m")
    t_th: tuple[float, ...] = _range_setting((0.0, 300.0), "cap on every point's T_max", "s")
    zero_cap_share: float = setting(
        0.25,
        doc="share of contexts whose cap is exactly 0 s (a hole-free cell), whatever the range of t_th",
        ge=0.0,
        le=1.0,
    )
    channels: str = setting("own", doc="own: every UAV its own channel (K = N, the paper's)", choices=("own",))

    def check(self) -> None:
        for key in KEYS:
            value = getattr(self, key)
            words = f"context.{key}={show(list(value))}"
            if len(value) != 2:
                raise ConfigError(f"{words}: allowed [low, high], two numbers with low <= high ({UNITS[key]})")
            lo, hi = (float(v) for v in value)
            if not lo <= hi:
                raise ConfigError(f"{words} is inverted: allowed [low, high] with low <= high ({UNITS[key]})")
            rule = rule_of(Scenario, key) if key != "t_th" else None
            for v in (lo, hi):
                if rule is not None:
                    rule.check(f"context.{key}", v, int if rule.integer else float)
                elif not 0.0 <= v <= MAX_CAP_S:
                    raise ConfigError(f"{words} is out of range: allowed caps in [0, {MAX_CAP_S:g}] s")
            object.__setattr__(self, key, (lo, hi))

    # ---- sampling -------------------------------------------------------------------------------
    def bounds(self) -> Tensor:
        """(2, 5): the low and high of each quantity of :data:`KEYS`."""
        return torch.tensor([list(getattr(self, k)) for k in KEYS], dtype=torch.float64).T.contiguous()

    def sample(self, n: int, generator: torch.Generator) -> Tensor:
        """``n`` contexts (n, 5) drawn from the distribution with ``generator``."""
        lo, hi = self.bounds()
        u = torch.rand(n, len(KEYS), generator=generator, dtype=torch.float64)
        x = lo + (hi - lo) * u
        x[:, 0] = torch.randint(int(self.N[0]), int(self.N[1]) + 1, (n,), generator=generator).to(torch.float64)
        zero = torch.rand(n, generator=generator, dtype=torch.float64) < self.zero_cap_share
        cap = KEYS.index("t_th")
        x[:, cap] = torch.where(zero, torch.zeros_like(x[:, cap]), x[:, cap])
        return x

    def outside(self, ctx: Tensor) -> list[str]:
        """The quantities of one context (5,) outside the declared ranges, in words ([] if none)."""
        out = []
        for j, key in enumerate(KEYS):
            lo, hi = getattr(self, key)
            v = float(ctx[j])
            if key == "t_th" and v == 0.0 and self.zero_cap_share > 0.0:
                continue  # a hole-free cell is in every distribution that draws one
            if not lo - 1e-9 * max(1.0, abs(lo)) <= v <= hi + 1e-9 * max(1.0, abs(hi)):
                out.append(f"{key}={v:g} {UNITS[key]} outside [{lo:g}, {hi:g}]")
        return out


def reach(ctx: Tensor, gamma0_db: float) -> Tensor:
    """R / rho of contexts (..., 5): the coverage radius of eq. (10), sqrt(gamma0 / gamma - H^2) (0 where
    the threshold is not met even under a UAV), over the cell radius."""
    gamma = 10.0 ** ((gamma0_db - ctx[..., 1]) / 10.0)
    r2 = (gamma - ctx[..., 3] ** 2).clamp(min=0.0)
    return r2.sqrt() / ctx[..., 2]


def _derived(ctx: Tensor, gamma0_db: float) -> Tensor:
    q = reach(ctx, gamma0_db)
    return torch.stack((q, ctx[..., 0] * q**2), -1)


def features(ctx: Tensor, dist: ContextSettings, gamma0_db: float) -> Tensor:
    """What a policy sees of contexts (..., 5): (..., 7) float32 in [-1, 1] (:data:`FEATURES`); a quantity
    the distribution fixes (low = high) reads 0, and the cap is normalised from 0 s where a zero cap is drawn."""
    lo, hi = dist.bounds()
    if dist.zero_cap_share > 0.0:  # a cap of 0 s is drawn whatever the range: it must read apart from the rest
        lo[KEYS.index("t_th")] = 0.0
    corners = _corners(dist)
    d = _derived(corners, gamma0_db)
    lo = torch.cat((lo, d.min(0).values))
    hi = torch.cat((hi, d.max(0).values))
    x = torch.cat((ctx, _derived(ctx, gamma0_db)), -1)
    width = hi - lo
    z = torch.where(width > 0, 2.0 * (x - lo) / torch.where(width > 0, width, 1.0) - 1.0, torch.zeros_like(x))
    return z.clamp(-1.0, 1.0).to(torch.float32)


def _corners(dist: ContextSettings) -> Tensor:
    """The 2^5 corners of the distribution's box (the derived features are monotone in each quantity)."""
    lo, hi = dist.bounds()
    idx = torch.cartesian_prod(*[torch.tensor([0, 1])] * len(KEYS))
    return torch.where(idx.bool(), hi, lo)


def scenario_of(base: Scenario, ctx: Tensor) -> Scenario:
    """The scenario of one context (5,): ``base`` (gamma0, the airframe) with its N, gamma, rho and H."""
    import dataclasses

    return dataclasses.replace(
        base,
        N=int(round(float(ctx[0]))),
        gamma_db=float(ctx[1]),
        rho=float(ctx[2]),
        H=float(ctx[3]),
        channels=None,
        threshold="snr",
        assignment="static",
    )


def describe(ctx: Tensor) -> str:
    """One context in words: ``N=5, gamma=2 dB, rho=4000 m, H=100 m, T_th=0 s``."""
    return (
        f"N={int(round(float(ctx[0])))}, gamma={float(ctx[1]):.4g} dB, rho={float(ctx[2]):.5g} m, "
        f"H={float(ctx[3]):.4g} m, T_th={float(ctx[4]):.4g} s"
    )
