"""The coverage backends (mostly the C kernel, ``coverage.backend=native``) on inputs built to break
them, and the kernel's fallbacks."""

import tempfile

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uavrl.core.errors import ConfigError
from uavrl.physics import native
from uavrl.physics import reference
from uavrl.physics.coverage import outage_maps, resolve_backend, user_grid

F64 = torch.float64


def check_against_reference(
    xy: torch.Tensor,
    pts: torch.Tensor,
    radius_sq: float,
    dt: float,
    levels: tuple[int, ...] | None = None,
    backend: str = "native",
) -> None:
    for wrap in (False, True):
        pc, tmax = outage_maps(xy, pts, radius_sq, dt, wrap, levels=levels, backend=backend)
        for b in range(xy.shape[0]):
            ref_pc, ref_tmax = reference.outage_maps_numpy(xy[b].numpy(), pts.numpy(), radius_sq, dt, wrap)
            np.testing.assert_array_equal(pc[b].numpy(), ref_pc)
            np.testing.assert_array_equal(tmax[b].numpy(), ref_tmax)


LEVELS = st.sampled_from([None, (1,), (7,), (64, 16, 4), (60, 12, 3, 1), (512, 8), (1000, 100)])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_uav=st.integers(1, 6),
    T=st.integers(1, 300),
    still=st.floats(0.0, 0.9),
    jumpy=st.booleans(),
    levels=LEVELS,
)
def test_random_walks_equal_brute_force(seed, n_uav, T, still, jumpy, levels):
    # Random walks with speeds changing by orders of magnitude, standing still for stretches
    # (zero steps) and, if jumpy, teleporting, cut into blocks of any size (T need not be a
    # multiple, blocks may be longer than T): the block bounds may not change a single answer.
    g = torch.Generator().manual_seed(seed)
    steps = torch.randn(2, n_uav, T, 2, generator=g, dtype=F64) * 10 ** (
        3 * torch.rand(2, n_uav, T, 1, generator=g, dtype=F64)
    )
    steps = steps * (torch.rand(2, n_uav, T, 1, generator=g, dtype=F64) > still)
    if jumpy:
        steps = steps + (torch.rand(2, n_uav, T, 1, generator=g, dtype=F64) < 0.02) * 5e3
    xy = torch.cumsum(steps, dim=2) - 2e3
    pts = (torch.rand(60, 2, generator=g, dtype=F64) - 0.5) * 8e3
    check_against_reference(xy, pts, 3000.0**2, 0.5, levels)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), levels=LEVELS)
def test_points_exactly_on_the_rim(seed, levels):
    # Integer lattice walks with R^2 = 25: many samples at d^2 == R^2 exactly (3-4-5 triangles),
    # where a bound that is off by rounding would flip the answer.
    g = torch.Generator().manual_seed(seed)
    steps = torch.randint(-2, 3, (2, 3, 200, 2), generator=g).to(F64)
    xy = torch.cumsum(steps, dim=2)
    ax = torch.arange(-12.0, 13.0, dtype=F64)
    pts = torch.cartesian_prod(ax, ax).flip(-1)  # rows of equal y: points are grouped in tiles
    check_against_reference(xy, pts, 25.0, 1.0, levels)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), levels=LEVELS, n=st.sampled_from([31, 61, 101]))
def test_grid_tiles_equal_brute_force(scenario, seed, levels, n):
    # The grid's rows are cut into tiles decided as a whole at the top level; UAVs at about the
    # paper's speeds (10-60 m/s) and turning, sampled every 2 s.
    g = torch.Generator().manual_seed(seed)
    pts, _ = user_grid(scenario.rho, n)
    heading = torch.cumsum(torch.randn(2, 5, 200, generator=g, dtype=F64) * 0.2, dim=2)
    speed = 10 + 50 * torch.rand(2, 5, 1, generator=g, dtype=F64)
    steps = torch.stack((heading.cos(), heading.sin()), -1) * (2 * speed)[..., None]
    xy = torch.cumsum(steps, dim=2) + (torch.rand(2, 5, 1, 2, generator=g, dtype=F64) - 0.5) * 6e3
    check_against_reference(xy, pts, scenario.coverage_radius_sq, 2.0, levels)


def test_single_sample_and_static_uavs():
    pts = torch.tensor([[0.0, 0.0], [5.0, 0.0], [5.0, 1e-9], [100.0, 0.0]], dtype=F64)
    for T in (1, 7):
        xy = torch.zeros(1, 2, T, 2, dtype=F64)
        xy[0, 1] = torch.tensor([3.0, 4.0])  # d^2 = 25 exactly to (0, 0)
        check_against_reference(xy, pts, 25.0, 2.0)


@pytest.mark.parametrize("levels", [(400, 80, 16), (60, 12, 3, 1), (7,), (100, 100, 20)])
def test_block_table_bounds_every_block_from_its_samples(levels, monkeypatch):
    """Each (design, level, block, UAV) record against its samples read directly: the centre of
    their box (bit for bit: min and max are exact, so composing the children's boxes may not change
    it) and the reach r + eps, r the largest distance from that centre rounded up by 1e-9 relative
    and 1e-9 m (outage.c), eps = 1e-6 R + 1e-9 m: equal to within that rounding."""
    g = torch.Generator().manual_seed(5)
    T, N, R2 = 997, 3, 1500.0**2  # T no multiple of any level: short tail blocks
    xy = torch.cumsum(torch.randn(2, N, T, 2, generator=g, dtype=F64) * 40, dim=2)
    one = native.block_table(xy, levels, R2, threads=1)[3]
    monkeypatch.setattr(native, "TABLE_GRAIN", 1)  # the 6 (design, UAV) rows split over 3 threads
    sizes, offset, per_design, tab = native.block_table(xy, levels, R2, threads=3)
    assert tab.shape == (2, per_design) and sizes.tolist() == list(levels)
    assert torch.equal(tab, one)  # every row filled once, whichever thread built it
    R = R2**0.5
    eps = 1e-6 * R + 1e-9
    for b in range(2):
        for level, size in enumerate(levels):
            for k in range(-(-T // size)):
                for n in range(N):
                    rec = tab[b, int(offset[level]) + (k * N + n) * native.RECORD :][: native.RECORD]
                    s = xy[b, n, k * size : (k + 1) * size]
                    centre = 0.5 * (s.amin(0) + s.amax(0))
                    assert rec[:2].tolist() == centre.tolist()
                    r = float((s - rec[:2]).norm(dim=-1).max())
                    assert rec[6] == pytest.approx(r * (1 + 1e-9) + 1e-9 + eps, rel=1e-12, abs=1e-9)


def test_threads_do_not_change_results(scenario):
    g = torch.Generator().manual_seed(1)
    xy = torch.cumsum(torch.randn(3, 5, 400, 2, generator=g, dtype=F64) * 40, dim=2)
    pts = (torch.rand(500, 2, generator=g, dtype=F64) - 0.5) * 8e3
    one = native.outage_counts(xy, pts, scenario.coverage_radius_sq, False, (40, 8, 2), threads=1)
    work = dict(native.LAST_WORK)
    many = native.outage_counts(xy, pts, scenario.coverage_radius_sq, False, (40, 8, 2), threads=3)
    assert torch.equal(one[0], many[0]) and torch.equal(one[1], many[1])
    # the threads take tiles from a shared counter: each is done once, and all their work is counted
    assert {k: v for k, v in native.LAST_WORK.items() if k != "threads"} == {
        k: v for k, v in work.items() if k != "threads"
    }
    assert native.LAST_WORK["threads"] == 3
    few = native.outage_counts(xy[:1], pts[:3], scenario.coverage_radius_sq, False, (40, 8, 2), threads=16)
    assert torch.equal(few[0], one[0][:1, :3]) and torch.equal(few[1], one[1][:1, :3])  # more threads than tiles


def test_backend_choice():
    assert resolve_backend("auto", "cpu") == "native"
    assert resolve_backend("auto", "cpu", n_uavs=65) == "torch"
    assert resolve_backend("auto", "cuda") == "torch"  # no device is touched: only its type is read
    with pytest.raises(ConfigError, match="coverage.backend=native handles at most 64 UAVs, got scenario.N=65"):
        resolve_backend("native", "cpu", n_uavs=65)
    with pytest.raises(ConfigError, match="coverage.backend=native runs on the CPU only"):
        resolve_backend("native", "cuda")
    with pytest.raises(ConfigError, match="coverage.backend='gpu' is not a known option"):
        resolve_backend("gpu")


def test_no_compiler_falls_back_or_fails_clearly(monkeypatch, tmp_path):
    # No cached library and no compiler: auto warns and uses torch; native is a ConfigError.
    monkeypatch.setenv("UAVRL_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler-uavrl")
    native.library.cache_clear()
    try:
        assert not native.available()
        with pytest.raises(ConfigError, match="coverage.backend=native: no C compiler found"):
            resolve_backend("native")
        with pytest.warns(RuntimeWarning, match="native kernel unavailable"):
            assert resolve_backend("auto") == "torch"
        assert list(tmp_path.iterdir()) == []  # nothing half-built left behind
    finally:
        native.library.cache_clear()


def test_failed_build_leaves_nothing(monkeypatch, tmp_path):
    bad = tmp_path / "src.c"
    bad.write_text("this is not C\n")
    out = tmp_path / "cache"
    monkeypatch.setenv("UAVRL_CACHE_DIR", str(out))
    monkeypatch.setattr(native, "SOURCE", bad)
    native.library.cache_clear()
    try:
        with pytest.raises(native.NativeUnavailable, match="compiling src.c failed"):
            native.library()
        assert list(out.iterdir()) == []
        monkeypatch.setattr(native, "SOURCE", native.Path(native.__file__).with_name("outage.c"))
        with pytest.raises(native.NativeUnavailable, match="compiling src.c failed"):
            native.library()  # the failure is kept: no rebuild on every call
        native.library.cache_clear()
        native.library()  # until it is forgotten
    finally:
        native.library.cache_clear()


def test_unwritable_cache_builds_in_the_temp_dir(monkeypatch, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv("UAVRL_CACHE_DIR", str(blocker / "cache"))  # cannot be created
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    native.library.cache_clear()
    try:
        built = [p.name for p in (tmp_path / "tmp").glob("uavrl-*/uavrl_outage_*.so")]
        assert not built
        native.library()
        built = [p.name for p in (tmp_path / "tmp").glob("uavrl-*/*")]
        assert len(built) == 1 and built[0].startswith("uavrl_outage_") and built[0].endswith(".so")
    finally:
        native.library.cache_clear()


@pytest.mark.parametrize("backend", ["native", "torch"])
def test_non_finite_positions(backend):
    # A NaN or infinite position is never covered (d^2 <= R^2 is false), in the brute force too;
    # the blocks holding one must not decide their other samples by a bound built without it.
    g = torch.Generator().manual_seed(7)
    xy = torch.cumsum(torch.randn(2, 3, 120, 2, generator=g, dtype=F64) * 30, dim=2)
    xy[0, 0, 5] = float("nan")
    xy[0, 1, 40:44, 0] = float("inf")
    xy[1, 2, 0] = float("-inf")
    pts = torch.cartesian_prod(torch.linspace(-300, 300, 13, dtype=F64), torch.linspace(-300, 300, 13, dtype=F64)).flip(
        -1
    )
    check_against_reference(xy, pts, 250.0**2, 1.0, (16, 4), backend)


def test_empty_inputs():
    xy = torch.zeros(2, 3, 10, 2, dtype=F64)
    pts = torch.zeros(4, 2, dtype=F64)
    count, longest = native.outage_counts(xy, pts[:0], 250.0**2, False, (4,))
    assert count.shape == (2, 0) and longest.shape == (2, 0)
    with pytest.raises(ValueError, match="at least one time sample"):
        native.outage_counts(xy[:, :, :0], pts, 250.0**2, False, (4,))
