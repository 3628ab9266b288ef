import os

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
# fixed rates for the time estimates (uavrl.shell.estimates): tests print the same estimate on every machine and
# never time probes under the suite's own load (tests/test_estimates.py measures them)
os.environ.setdefault(
    "UAVRL_RATES",
    '{"pairs": [4950, 14840000, 420750000], "seconds": [0.002, 0.006, 0.02], '
    '"shared_factor": 2.5, "figure_s": 0.3, "first_figures_s": 1.0, "startup_s": 3.0}',
)
torch.set_num_threads(min(2, torch.get_num_threads()))
# the shared test helpers' asserts explain their failures as a test module's do (registered before any
# test module imports them)
pytest.register_assert_rewrite("helpers")

from uavrl.physics import Scenario  # noqa: E402


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    return Scenario()
