"""Outage runs: the run statistics of a covered mask, shared by the disk path
(:mod:`uavrl.physics.coverage`) and the shared-channel path (:mod:`uavrl.physics.interference`).

In samples: covered count, outage prefix (the leading run), outage suffix (the trailing run) and
longest outage run of each row.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from uavrl.core.lazy import lazy_import

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

Stats = tuple["Tensor", "Tensor", "Tensor", "Tensor"]
"""Run statistics of a time block, in samples: covered count, outage prefix, outage suffix, longest outage."""


def run_stats(covered: Tensor) -> Stats:
    """Stats of each row of a (..., L) covered mask."""
    L = covered.shape[-1]
    idx = torch.arange(L, device=covered.device, dtype=torch.int32)
    last = torch.where(covered, idx, -1).cummax(dim=-1).values  # last covered index at or before
    run = idx - last  # outage run length ending at each sample (0 where covered)
    pre = torch.where(covered.any(-1), covered.to(torch.int8).argmax(-1), L)
    return covered.sum(-1, dtype=torch.int32), pre.int(), run[..., -1].int(), run.amax(-1).int()
