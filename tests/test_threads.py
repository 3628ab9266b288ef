"""The hot path's thread and memory policies (uavrl.physics.threads, uavrl.physics.allocator): free cores,
torch threads, kernel threads, freed buffers kept."""

from __future__ import annotations

import pytest
import torch

from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve, native
from uavrl.physics import threads as th


def test_busy_elsewhere_subtracts_this_process():
    # 2 s of wall time, the allowed cores busy for 3 CPU-s, 1 CPU-s of it ours: others kept 1 core busy.
    assert th.busy_elsewhere((10.0, 100.0, 5.0), (12.0, 103.0, 6.0)) == 1.0
    # our own work alone is not a neighbour, and a clock that did not move says nothing
    assert th.busy_elsewhere((10.0, 100.0, 5.0), (12.0, 104.0, 9.0)) == 0.0
    assert th.busy_elsewhere((10.0, 100.0, 5.0), (10.0, 104.0, 5.0)) == 0.0


def test_free_from_busy_rounds_to_the_nearest_core():
    assert th.free_from_busy(2, 0.0) == 2
    assert th.free_from_busy(2, 0.49) == 2
    assert th.free_from_busy(2, 0.5) == 1  # half a core busy elsewhere: take one
    assert th.free_from_busy(2, 1.0) == 1
    assert th.free_from_busy(2, 5.0) == 1  # never below one
    assert th.free_from_busy(16, 3.4) == 13
    assert th.free_from_busy(4, -1.0) == 4  # never above the allowed


def test_torch_threads_for_small_and_large_work(monkeypatch):
    monkeypatch.setattr(th, "free_cores", lambda: 3)
    assert th.torch_threads_for(th.TORCH_PARALLEL_ELEMENTS, 8) == 1
    assert th.torch_threads_for(th.TORCH_PARALLEL_ELEMENTS + 1, 8) == 3  # capped at the free cores
    assert th.torch_threads_for(th.TORCH_PARALLEL_ELEMENTS + 1, 2) == 2
    assert th.torch_threads_for(10**9, 1) == 1


def test_kernel_threads_from_work_and_free_cores(monkeypatch):
    monkeypatch.setattr(th, "free_cores", lambda: 2)
    w = th.KERNEL_WORK_PER_THREAD
    assert th.kernel_threads(10 * w, 4, 16) == 4  # coverage.threads fixes the count
    assert th.kernel_threads(w, None, 16) == 1  # one thread's worth of work
    assert th.kernel_threads(2 * w - 1, None, 16) == 1
    assert th.kernel_threads(3 * w, None, 16) == 2  # capped at the free cores
    assert th.kernel_threads(3 * w, None, 1) == 1  # a sweep worker's share of one core
    monkeypatch.setattr(th, "free_cores", lambda: 8)
    assert th.kernel_threads(3 * w, None, 16) == 3  # capped by the work


def test_free_cores_reads_this_machine():
    n = th.free_cores()
    assert 1 <= n <= th.allowed_cores()


def test_torch_threads_restores_the_count():
    old = torch.get_num_threads()
    with th.torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == old


def test_evaluation_runs_torch_on_one_thread_and_restores(monkeypatch):
    # A batch-1 evaluation at a small resolution: its torch ops run on one thread, the caller's
    # count is back afterwards, and the kernel ran on one thread (one thread's worth of work).
    seen = []
    c = make_curve("spiral", Scenario())
    real = type(c).local_polar

    def spy(self, *a, **k):
        seen.append(torch.get_num_threads())
        return real(self, *a, **k)

    monkeypatch.setattr(type(c), "local_polar", spy)
    old = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        ev = evaluate_designs(
            c, torch.tensor([[0.77, 13.4163]], dtype=torch.float64), spec=CoverageSpec(grid_n=21, dt=5.0)
        )
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(old)
    assert seen and set(seen) == {1}
    assert ev.cov.pc.shape[0] == 1
    if native.available():
        assert native.LAST_WORK["threads"] == 1


def test_the_memory_policy_reuses_freed_buffers_without_page_faults(monkeypatch):
    # The reason for the policy (uavrl.physics.allocator): an evaluation's 0.4-0.8 MB temporaries
    # must reuse freed heap, not fault in fresh pages each time. 20 rounds of a 1 MB tensor touch
    # 5120 pages when each round maps afresh; with the policy only the first round may fault.
    import resource

    from uavrl.physics import allocator

    monkeypatch.delenv("UAVRL_MALLOC", raising=False)
    if not allocator.keep_freed_memory.__wrapped__():
        pytest.skip("the C library has no mallopt")
    torch.ones(1 << 17, dtype=torch.float64).sum()  # the first round may take pages from the kernel
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(20):
        torch.ones(1 << 17, dtype=torch.float64).sum()
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    # At most two rounds' pages (512): a small allocation between rounds can split the freed chunk,
    # so that one later round grows the heap once (256-257 faults in about one run of five); without
    # the policy every round faults (5120), with a planted 64 KiB threshold too.
    assert faults <= 512, faults


def test_the_memory_policy_can_be_left_off(monkeypatch):
    from uavrl.physics import allocator

    monkeypatch.setenv("UAVRL_MALLOC", "default")
    assert allocator.keep_freed_memory.__wrapped__() is False


def test_power_beside_coverage_only_where_the_kernel_gets_two_threads(monkeypatch):
    from uavrl.physics.coverage import power_beside_coverage

    c = make_curve("oval", Scenario())
    spec = CoverageSpec(grid_n=41, dt=1.0, backend="native")
    batch = torch.cat([c.default_design()] * 64)
    monkeypatch.setattr(native, "default_threads", lambda: 2)
    monkeypatch.setattr(th, "free_cores", lambda: 2)
    assert power_beside_coverage(c, batch, spec, 1.0)  # 64 x 1000 power samples
    monkeypatch.setattr(th, "free_cores", lambda: 1)  # a busy neighbour: one after the other
    assert not power_beside_coverage(c, batch, spec, 1.0)
    monkeypatch.setattr(th, "free_cores", lambda: 2)
    assert not power_beside_coverage(c, batch, CoverageSpec(grid_n=41, dt=1.0, threads=1), 1.0)  # a sweep worker's
    assert not power_beside_coverage(c, batch, CoverageSpec(grid_n=41, dt=1.0, backend="torch"), 1.0)
    assert not power_beside_coverage(c, batch[:1], spec, 1.0)  # one design: 1000 power samples, too few
    assert power_beside_coverage(c, batch[:10], spec, 1.0)  # ten: 10 000, enough
    assert not power_beside_coverage(c, batch[:10], spec, 1.01)  # 10 x 991
    assert not power_beside_coverage(c, batch, CoverageSpec(grid_n=5, dt=10.0), 1.0)  # too little coverage work


@pytest.mark.parametrize("family", ["spiral", "oval"])
def test_power_beside_coverage_gives_the_same_numbers(monkeypatch, family):
    # the power on a second thread while the maps are computed: bit for bit what one after the other gives
    from uavrl.physics import EnergySpec

    c = make_curve(family, Scenario())
    params = torch.cat([c.default_design()] * 3) * torch.tensor([1.0, 0.9, 0.8]).reshape(3, 1)
    params[:, c.tau_index] = c.default_design()[0, c.tau_index]
    params = c.project(params)
    spec = CoverageSpec(grid_n=31, dt=2.0)
    got = {}
    for beside in (False, True):
        monkeypatch.setattr(th, "power_beside_coverage", lambda work, samples, requested, default, b=beside: b)
        got[beside] = evaluate_designs(c, params, EnergySpec(), spec)
    assert torch.equal(got[True].avg_power_w, got[False].avg_power_w)
    assert torch.equal(got[True].cov.pc, got[False].cov.pc) and torch.equal(got[True].cov.tmax, got[False].cov.tmax)


def test_power_beside_coverage_reports_the_power_error_first(monkeypatch):
    # a family whose power fails while the coverage path fails too: the power's error, as one after the other
    from uavrl.core.errors import ConfigError
    from uavrl.physics import EnergySpec
    from uavrl.physics import evaluator

    c = make_curve("oval", Scenario())
    monkeypatch.setattr(th, "power_beside_coverage", lambda work, samples, requested, default: True)

    def broken_power(*args, **kwargs):
        raise ValueError("the power broke")

    def broken_coverage(*args, **kwargs):
        raise RuntimeError("the coverage broke")

    monkeypatch.setattr(c, "average_power", broken_power)
    monkeypatch.setattr(evaluator, "coverage", broken_coverage)
    with pytest.raises(ValueError, match="the power broke"):
        evaluate_designs(c, c.default_design(), EnergySpec(), CoverageSpec(grid_n=11, dt=5.0))
    # an energy step longer than the flight is refused before any map is computed
    monkeypatch.setattr(c, "average_power", make_curve("oval", Scenario()).average_power)
    maps = []
    monkeypatch.setattr(evaluator, "coverage", lambda *args, **kwargs: maps.append(args))
    with pytest.raises(ConfigError, match="energy.dt"):
        evaluate_designs(c, c.default_design(), EnergySpec(dt=1e6), CoverageSpec(grid_n=11, dt=5.0))
    assert maps == []
