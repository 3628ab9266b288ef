import os

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
torch.set_num_threads(min(2, torch.get_num_threads()))

from uavrl.physics import Scenario  # noqa: E402


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    return Scenario()
