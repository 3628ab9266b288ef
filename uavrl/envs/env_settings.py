"""``env.*``: the MDP over parameter space and the training resolution every solver searches at."""

from __future__ import annotations

from dataclasses import dataclass

from uavrl.core.errors import ConfigError
from uavrl.core.settings import Settings, setting


@dataclass(frozen=True)
class EnvSettings(Settings):
    """The paper's MDP (Sec. IV.A) and the resolution designs are scored at while searching."""

    section = "env"

    batch_size: int = setting(16, doc="designs stepped at once", ge=1, le=65_536, integer=True)
    n_steps: int = setting(
        20, doc="steps per episode (truncation, TorchRL's StepCounter)", ge=1, le=1_000_000, integer=True
    )
    step: float = setting(0.1, doc="one action unit moves a parameter by this fraction of half its box", gt=0.0, le=2.0)
    start: str = setting(
        "random", doc="random (uniform in the box) | fixed (the design in curve.*)", choices=("random", "fixed")
    )
    grid_n: int = setting(41, doc="training resolution: grid points a side", ge=3, integer=True)
    dt: float = setting(1.0, doc="training resolution: time between coverage samples", unit="s", gt=0.0)
    num_workers: int = setting(
        1, doc="processes stepping the environment (TorchRL ParallelEnv when > 1)", ge=1, le=256, integer=True
    )

    def check(self) -> None:
        if self.batch_size % self.num_workers:
            raise ConfigError(
                f"env.batch_size={self.batch_size} must be a multiple of "
                f"env.num_workers={self.num_workers} (each worker steps the same share)"
            )
