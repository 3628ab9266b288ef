"""The figure conventions of :mod:`uavrl.reporting.plots`: fixed colour limits, levels, notes and titles; paths."""

import math

import numpy as np
import pytest
from matplotlib.patches import Circle

from uavrl.reporting import plots
from uavrl.physics import CoverageSpec, Scenario
from uavrl.physics.coverage import user_grid
from uavrl.physics.curves import make_curve


def disk(n: int, value: float) -> np.ndarray:
    """An (n, n) map of ``value`` inside the cell's grid points, NaN outside (as CoverageResult.as_grid)."""
    mask = user_grid(Scenario().rho, n)[1].numpy()
    return np.where(mask, value, np.nan)


@pytest.fixture
def spiral():
    return make_curve("spiral", Scenario())


def test_limits_are_the_window_and_zero_to_one():
    facts = plots.MapFacts(1000.0)
    assert plots.map_limits(facts) == {"tmax": (0.0, 1000.0), "pc": (0.0, 1.0)}
    assert plots.map_limits(plots.MapFacts(4000.0))["tmax"] == (0.0, 4000.0)


def test_facts_take_the_window_of_the_design(spiral):
    p = spiral.default_design().reshape(-1).numpy()
    assert plots.map_facts(spiral, CoverageSpec(), p).window_s == 1000.0
    # steady: one period of the design's motion, 4 legs of tau = 1000 s (period4)
    assert plots.map_facts(spiral, CoverageSpec(window="steady"), p).window_s == 4000.0
    f = plots.map_facts(
        spiral,
        CoverageSpec(hole_threshold=0.8),
        p,
        {"avg_power_w": 101.8, "tmax_worst_s": 34.2, "feasible": False},
        {"name": "P4", "t_th_s": 1.0},
    )
    assert (f.hole_threshold, f.t_th_s, f.power_w, f.tmax_worst_s, f.feasible, f.problem) == (
        0.8,
        1.0,
        101.8,
        34.2,
        False,
        "P4",
    )
    # no problem (uavrl.evaluate): feasibility is not judged
    assert plots.map_facts(spiral, CoverageSpec(), p, {"feasible": True}).feasible is None


def test_bad_facts_name_the_field():
    with pytest.raises(ValueError, match="window_s"):
        plots.MapFacts(0.0)
    with pytest.raises(ValueError, match="hole_threshold"):
        plots.MapFacts(1000.0, 1.5)


def test_contour_levels_only_where_the_map_crosses_them():
    pc = disk(21, 1.0)
    pc[10, 3:8] = [0.5, 0.7, 0.9, 0.95, 0.99]
    assert plots.contour_levels(pc, [0.9]) == [0.9]
    assert plots.contour_levels(pc, [0.4, None, 1.0]) == []  # below the least, no level, the greatest itself
    assert plots.contour_levels(disk(21, 0.93), [0.9]) == []
    assert plots.contour_levels(np.full((5, 5), np.nan), [0.9]) == []


def test_a_fully_covered_cell_reads_all_covered(spiral):
    """T_max = 0 and P_c = 1 everywhere: the fixed scales, not -0.1..0.1 s and 0.9..1.1, and a note."""
    facts = plots.MapFacts(1000.0, 0.9, 1.0)
    pc, tmax = disk(41, 1.0), disk(41, 0.0)
    assert plots.all_covered(pc, tmax)
    notes = plots.map_notes(pc, tmax, facts)
    assert notes["tmax"].startswith("all covered") and notes["pc"].startswith("all covered")
    fig = plots.maps_figure(spiral, spiral.default_design().reshape(-1).numpy(), pc, tmax, facts)
    try:
        images = [im for ax in fig.axes for im in ax.get_images()]
        assert [im.get_clim() for im in images] == [(0.0, 1000.0), (0.0, 1.0)]
        texts = [t.get_text() for ax in fig.axes for t in ax.texts]
        assert "all covered: T_max = 0 s at every point" in texts and "all covered: P_c = 1 at every point" in texts
        assert not any(ax.collections for ax in fig.axes[:2])  # no level crossed: no contour
    finally:
        plots.plt.close(fig)


def test_a_level_the_map_does_not_cross_gets_a_note():
    facts = plots.MapFacts(1000.0, 0.9, 1.0)
    pc, tmax = disk(21, 0.95), disk(21, 0.5)
    pc[10, 10], tmax[10, 10] = 1.0, 0.0
    assert plots.map_notes(pc, tmax, facts) == {
        "tmax": "T_max <= T_th = 1 s at every point",
        "pc": "no hole: P_c >= 0.9 at every point",
    }
    assert plots.map_notes(disk(21, 0.5), disk(21, 30.0) + np.eye(21), facts) == {
        "tmax": "T_max > T_th = 1 s at every point",
        "pc": "P_c < 0.9 at every point",
    }
    assert plots.map_notes(np.full((3, 3), np.nan), np.full((3, 3), np.nan), facts)["pc"] == "not computed"


def test_contours_at_the_hole_threshold_and_the_cap(spiral):
    r = np.hypot(*np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41)))
    pc, tmax = np.where(r <= 1, 1.0 - 0.5 * r, np.nan), np.where(r <= 1, 50.0 * r, np.nan)
    fig = plots.maps_figure(
        spiral, spiral.default_design().reshape(-1).numpy(), pc, tmax, plots.MapFacts(1000.0, 0.9, 10.0)
    )
    try:
        levels = [list(c.levels) for ax in fig.axes[:2] for c in ax.collections if hasattr(c, "levels")]
        assert levels == [[10.0], [0.9]]
        labels = [t.get_text() for ax in fig.axes[:2] for t in ax.get_legend().get_texts()]
        assert labels == ["T_th = 10 s (the cap)", "P_c = 0.9 (hole threshold)"]
        assert "T_max: longest outage [s]\n0 to the 1000 s window, square-root scale" in [
            ax.get_ylabel() for ax in fig.axes
        ]
        assert "coverage probability P_c" in [ax.get_ylabel() for ax in fig.axes]
    finally:
        plots.plt.close(fig)


def test_a_short_outage_stands_out_from_full_coverage():
    """On the T_max map's square-root scale an outage of 4.2 % of the window (Fig. 9's 42 s of 1000 s)
    sits at sqrt(0.042) = 0.205 of the colour range (a linear scale: 0.042), the window's end at 1
    and full coverage at 0, whatever the window; P_c stays linear from 0 to 1."""
    for window in (40.0, 1000.0):
        norm = plots.map_norm("tmax", plots.MapFacts(window))
        assert float(norm(0.042 * window)) == pytest.approx(0.042**0.5, rel=1e-12)
        assert (float(norm(0.0)), float(norm(window))) == (0.0, 1.0)
    assert float(plots.map_norm("pc", plots.MapFacts(1000.0))(0.9)) == pytest.approx(0.9, rel=1e-12)
    assert plots.tmax_ticks(1000.0) == [0.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0]
    assert plots.tmax_ticks(40.0) == [0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0]


def test_title_gives_units_and_the_numbers(spiral):
    p = np.array([0.77, 13.4163, 1000.0])
    facts = plots.MapFacts(1000.0, 0.9, 1.0, 101.84, 34.25, False, "P4")
    assert plots.maps_title(spiral, p, facts) == (
        "spiral: k=0.77, zeta=13.4163 rad, tau=1000 s\n"
        "average power 101.8 W, worst T_max 34.25 s, P4 (T_th = 1 s): INFEASIBLE"
    )
    assert plots.facts_text(plots.MapFacts(1000.0, power_w=98.3, tmax_worst_s=0.0, feasible=True, problem="P1")) == (
        "average power 98.3 W, worst T_max 0 s, P1: feasible"
    )
    assert plots.facts_text(plots.MapFacts(1000.0)) == ""
    assert plots.maps_title(spiral, p, plots.MapFacts(1000.0)) == "spiral: k=0.77, zeta=13.4163 rad, tau=1000 s"


def test_rim_pixels_take_their_nearest_point_and_the_image_is_clipped(spiral):
    """The grid points exactly on the rim ((+-rho, 0), (0, +-rho) of an odd grid) stood out of the
    disk as single pixels; filled to the rim and clipped to the circle they do not."""
    n = 101
    mask = user_grid(Scenario().rho, n)[1].numpy()
    assert mask[50, 100] and mask[50, 0] and mask[0, 50] and mask[100, 50]  # the points on the rim
    assert not mask[49, 100] and not mask[51, 100]  # their neighbours along the rim are outside
    data = np.where(mask, np.add.outer(np.arange(n), np.arange(n)).astype(float), np.nan)
    filled = plots.filled_to_rim(data)
    assert np.isfinite(filled).all() and np.array_equal(filled[mask], data[mask])
    assert filled[49, 100] in (data[50, 100], data[49, 99])  # a nearest grid point of the cell
    fig = plots.maps_figure(
        spiral, spiral.default_design().reshape(-1).numpy(), disk(n, 1.0), disk(n, 5.0), plots.MapFacts(1000.0)
    )
    try:
        for ax in fig.axes[:2]:
            rims = [c for c in ax.patches if isinstance(c, Circle)]
            assert [c.radius for c in rims] == [pytest.approx(Scenario().rho / 1000.0)]  # the rim drawn, in km
            assert ax.get_images()[0].get_clip_path() is not None
            # pixels centred on the grid's points linspace(-rho, rho, n): the rim points drawn on the rim
            half = Scenario().rho / 1000.0 / (n - 1)
            rho = Scenario().rho / 1000.0
            assert ax.get_images()[0].get_extent() == pytest.approx([-rho - half, rho + half, -rho - half, rho + half])
    finally:
        plots.plt.close(fig)


# ---- paths ------------------------------------------------------------------------------------------
def test_path_spacing_and_length():
    rho = 3000.0
    assert plots.path_spacing(20 * math.pi * rho, rho) == pytest.approx(rho / 20)  # 10 circles of radius rho
    assert plots.path_spacing(0.0, rho) == math.inf
    square = np.array([[[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]], dtype=float)
    assert plots.path_length(square) == pytest.approx(4.0)
    assert plots.path_length(np.concatenate([square, 2 * square])) == pytest.approx(12.0)


def test_headings_point_along_the_first_move():
    xy = np.array([[[0, 0], [0, 0], [2, 0]], [[1, 1], [1, 3], [1, 5]], [[1, 1], [1, 1], [1, 1]]], dtype=float)
    assert plots.headings(xy).tolist() == [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]


def test_uavs_on_one_circle_are_told_apart():
    """Five UAVs of a formation fly one circle: each a colour, a dot at t = 0 and an arrow."""
    curve = make_curve("formation", Scenario())
    fig = plots.paths_figure(curve, curve.default_design().reshape(-1).numpy())
    try:
        (ax,) = fig.axes
        labels = ax.get_legend_handles_labels()[1]
        assert [x for x in labels if x.startswith("UAV ")] == [f"UAV {i}" for i in range(1, 6)]
        dots = [ln for ln in ax.lines if ln.get_marker() == "o"]
        assert len(dots) == 5 and len({ln.get_color() for ln in dots}) == 5
        arrows = [a for a in ax.texts if getattr(a, "arrow_patch", None) is not None]
        assert len(arrows) == 5
        rho = Scenario().rho / 1000.0
        assert ax.get_xlim() == pytest.approx((-1.08 * rho, 1.08 * rho)) and ax.get_ylim() == ax.get_xlim()
    finally:
        plots.plt.close(fig)


def test_a_dense_spiral_draws_one_leg():
    """Table 4a's spiral (zeta = 65.7 rad, Fig. 8): one leg of UAV 1, the others by their dots and arrows."""
    curve = make_curve("spiral", Scenario())
    p = np.array([0.49962, 65.69698557, 1000.0])
    fig = plots.paths_figure(curve, p)
    try:
        (ax,) = fig.axes
        paths = [ln for ln in ax.lines if len(ln.get_xdata()) > 2 and ln.get_linestyle() == "-"]
        assert [ln.get_label() for ln in paths] == ["one leg of UAV 1's path (1000 s)"]
        r = np.hypot(paths[0].get_xdata(), paths[0].get_ydata())
        assert r[0] == pytest.approx(0.0, abs=1e-9) and r[-1] == pytest.approx(Scenario().rho / 1000.0)  # centre to rim
        assert len([ln for ln in ax.lines if ln.get_marker() == "o"]) == 5
    finally:
        plots.plt.close(fig)


# ---- log colour scales ----------------------------------------------------------------------------
def test_two_huge_cells_do_not_squash_the_rest():
    """18 answers of 100-200 W and two of 24 kW and 310 kW: the scale spans the 100-200 W, the two
    take the top colour (the bar's arrow)."""
    values = [100.0 + 100.0 * i / 17 for i in range(18)] + [2.4e4, 3.1e5]
    lo, hi = plots.robust_log_limits(values)
    assert lo == 100.0 and 200.0 <= hi <= 400.0
    norm, extend = plots.log_norm(values)
    assert (norm.vmin, norm.vmax, extend) == (lo, hi, "max")
    assert plots.robust_log_limits([150.0] * 4) == pytest.approx((130.0, 170.0))  # 150 W +-10 %, outward
    assert plots.robust_log_limits([]) == (100.0, 1000.0)
    assert plots.log_norm([100.0, 1e3, 1e4])[1] == "neither"


def test_log_ticks_are_readable():
    assert plots.log_ticks(100.0, 250.0) == [100.0, 150.0, 200.0]
    assert plots.log_ticks(98.0, 3.1e5) == [100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 2e5]
    assert plots.log_ticks(120.0, 480.0) == [150.0, 200.0, 300.0, 400.0]
    assert plots.log_ticks(120.0, 180.0) == [120.0, 150.0, 180.0]
    assert plots.log_ticks(121.0, 129.0) == [120.0, 130.0]
    assert [plots.tick_label(w) for w in (200.0, 1500.0, 2e4, 3e6)] == ["200", "1500", "20k", "3M"]
    with pytest.raises(ValueError):
        plots.log_ticks(0.0, 1.0)


def test_log_colour_bar_shows_its_ticks():
    fig, ax = plots.plt.subplots()
    try:
        norm, extend = plots.log_norm([100.0 + i for i in range(0, 101, 5)] + [3e5])
        bar = plots.log_colour_bar(fig, ax, plots.plt.get_cmap("viridis"), norm, extend, "least average power [W]")
        assert list(bar.get_ticks()) == plots.log_ticks(norm.vmin, norm.vmax)
        assert [t.get_text() for t in bar.ax.get_yticklabels()] == [plots.tick_label(t) for t in bar.get_ticks()]
        assert bar.extend == "max" and bar.ax.get_ylabel() == "least average power [W]"
    finally:
        plots.plt.close(fig)


def test_fig12_names_its_fronts_points():
    """Each panel's box gives the dense front's points of the scan's designs (not the scan's size as
    the front's); one legend for the panels, in columns."""
    from uavrl.reproduce.figures import LEGEND_COLUMNS, front_notes, tradeoff_figure

    front = [{"tmax_worst_s": 10.0, "avg_power_w": 300.0}, {"tmax_worst_s": 50.0, "avg_power_w": 110.0}]
    t = {
        "dense": {"front": front, "evaluations": 81},
        "nsga2": {"front": front[:1], "evaluations": 200, "hv_ratio": 0.99},
    }
    notes = [
        "dense front: 2 of 81 designs",
        "no design of the dense scan below T_max = 10 s",
        "NSGA-II front: 1 of 200 evaluations, HV 99.000 % of the dense front's",
    ]
    assert front_notes(t) == notes
    assert front_notes(t, {"front": front, "evaluations": 300})[-1] == "free-form, tau searched: 2 of 300 evaluations"
    fig = tradeoff_figure({"spiral": t, "oval": t})
    try:
        (legend,) = fig.legends
        labels = [x.get_text() for x in legend.get_texts()]
        assert labels == ["dense front", "caps T_th no design of the dense scan meets", "NSGA-II front"]  # once each
        assert legend._ncols == LEGEND_COLUMNS == 3
        assert [x.get_text() for x in fig.axes[0].texts] == ["\n".join(notes)]
    finally:
        plots.plt.close(fig)


def test_the_reproductions_pairs_share_one_scale():
    """fig05 (the paper's Oval 2 beside our optimum, P2): two designs, the same colour limits and axes."""
    curve = make_curve("oval", Scenario())
    figs = []
    try:
        for design, tmax in (([2510.0, 4000.0, 1000.0], 0.0), ([2000.0, 3000.0, 1000.0], 40.0)):
            p = np.array(design)
            facts = plots.map_facts(curve, CoverageSpec(), p)
            figs.append(plots.maps_figure(curve, p, disk(21, 1.0), disk(21, tmax), facts))
            figs.append(plots.paths_figure(curve, p, samples=400))
        clims = [[im.get_clim() for ax in f.axes for im in ax.get_images()] for f in figs[::2]]
        assert clims[0] == clims[1] == [(0.0, 1000.0), (0.0, 1.0)]
        limits = [(f.axes[0].get_xlim(), f.axes[0].get_ylim()) for f in figs[1::2]]
        assert limits[0] == limits[1]
    finally:
        for f in figs:
            plots.plt.close(f)
