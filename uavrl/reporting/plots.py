"""Figures and their conventions, the one place for them: T_max and P_c heat maps in the style of
the paper's Figs. 1-2 (:func:`plot_maps`), the UAV paths (:func:`plot_paths`), every solver's
convergence (:func:`plot_best_so_far`, ``convergence.png``), the training curves of ``uavrl.train``
(:func:`plot_training`, ``learning_curve.png``), and :func:`save_figure`, which every figure writer
of uavrl (the reproduction's, the plan's, the comparison's, the front's, the scan's) writes through.

Maps: T_max from 0 to the coverage window in s on a square-root scale (a short outage stands out
from full coverage), P_c from 0 to 1, whatever the design (maps side by
side compare by colour); the rim drawn; the hole threshold (``coverage.hole_threshold``) and a
problem's cap on T_max contoured; titles with units, the design's average power, worst T_max and
feasibility (:class:`MapFacts`, from the caller).

Curves: x is objective evaluations (convergence) or frames (training), from 0 to the run's end;
the best so far is drawn in the problem's order (:func:`best_so_far`), never getting worse, one panel
per feasibility phase; a curve of few points (a short run) gets markers; a panel of positive values
spanning more than :data:`LOG_SPAN` is on a log scale; a panel with nothing to draw says why.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from uavrl.physics import Curve  # noqa: E402

if TYPE_CHECKING:
    from uavrl.physics.coverage import CoverageSpec


def save_figure(fig: object, path: Path) -> None:
    """Write ``fig`` as a PNG to ``path`` atomically (a link at ``path`` is replaced, never written through)."""
    import io

    from uavrl.shell.runs import atomic_write

    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format="png")
    atomic_write(Path(path), buf.getvalue())


TITLE_PARAMS = 6
"""A design of more parameters is named in a title by its period and size only (the numbers are in
the run's results)."""


def _title(curve: Curve, params: np.ndarray) -> str:
    """The design as ``name=value unit`` pairs (``k=0.77, zeta=13.4163 rad, tau=1000 s``); a design of
    more than :data:`TITLE_PARAMS` parameters by its size and tau."""
    tau = f"tau={float(params[curve.tau_index]):g} s"
    if len(params) > TITLE_PARAMS:
        return f"{len(params)} parameters, {tau}"
    return ", ".join(f"{p.name}={v:g}" + (f" {p.unit}" if p.unit else "") for p, v in zip(curve.params, params))


# ---- coverage maps ------------------------------------------------------------------------------
@dataclass(frozen=True)
class MapFacts:
    """What a maps figure states beside the maps: the colour scale's top (the coverage window), the
    levels it contours and the design's numbers for its title (None: not known to the caller, left out)."""

    window_s: float
    """The coverage window in s: T_max is drawn from 0 to it (a point never covered has T_max = the window)."""
    hole_threshold: float = 0.9
    """P_c below this is a coverage hole (``coverage.hole_threshold``): contoured on the P_c map."""
    t_th_s: float | None = None
    """The problem's cap on T_max in s (P4's T_th), contoured on the T_max map; None: no cap."""
    power_w: float | None = None
    """The design's average power in W."""
    tmax_worst_s: float | None = None
    """The design's worst T_max over the cell in s."""
    feasible: bool | None = None
    """Whether the design is feasible for ``problem``; None: no problem judged it (``uavrl.evaluate``)."""
    problem: str | None = None
    """The problem's name (``P4``)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.window_s) and self.window_s > 0):
            raise ValueError(f"window_s={self.window_s!r} is out of range: allowed > 0 (s)")
        if not 0.0 <= self.hole_threshold <= 1.0:
            raise ValueError(f"hole_threshold={self.hole_threshold!r} is out of range: allowed 0 to 1")


def map_facts(
    curve: Curve,
    spec: CoverageSpec,
    params: np.ndarray,
    record: Mapping[str, Any] | None = None,
    problem: Mapping[str, Any] | None = None,
) -> MapFacts:
    """The facts of design ``params``'s maps at ``spec``: its window (s), the hole threshold, and from
    ``record`` (a design's summary: ``avg_power_w``, ``tmax_worst_s``, ``feasible``) and ``problem``
    (a result's ``problem``: ``name``, ``t_th_s``) the numbers of its title."""
    from uavrl.physics.coverage import window_lengths

    window = float(window_lengths(curve, spec, torch.as_tensor(params, dtype=torch.float64)[None])[0])
    record, problem = record or {}, problem or {}
    feasible = record.get("feasible") if problem else None
    return MapFacts(
        window,
        spec.hole_threshold,
        problem.get("t_th_s"),
        record.get("avg_power_w"),
        record.get("tmax_worst_s"),
        None if feasible is None else bool(feasible),
        problem.get("name"),
    )


def map_limits(facts: MapFacts) -> dict[str, tuple[float, float]]:
    """The fixed colour limits of the two maps: T_max in s from 0 to the window, P_c from 0 to 1 (the
    same for every design of a window, so maps side by side compare by colour)."""
    return {"tmax": (0.0, facts.window_s), "pc": (0.0, 1.0)}


TMAX_GAMMA = 0.5
"""The T_max map's colour scale is (T_max / window)^TMAX_GAMMA: a square root, so that an outage of a
few per cent of the window (Fig. 9's 42 s of 1000 s: 0.2 of the scale) stands out from full
coverage, which a linear scale draws in nearly the same colour."""


def map_norm(kind: str, facts: MapFacts) -> Any:
    """The colour normalisation of map ``kind`` over its fixed limits (:func:`map_limits`): T_max on
    the square-root scale of :data:`TMAX_GAMMA`, P_c linear."""
    from matplotlib.colors import Normalize, PowerNorm

    lo, hi = map_limits(facts)[kind]
    return PowerNorm(TMAX_GAMMA, vmin=lo, vmax=hi) if kind == "tmax" else Normalize(vmin=lo, vmax=hi)


def tmax_ticks(window_s: float) -> list[float]:
    """Colour-bar ticks of the T_max map: 0, the window, and round values between that the square-root
    scale spreads evenly (1, 2, 5 x 10^k from 2 % to 70 % of the window)."""
    ticks = [0.0]
    for e in range(math.floor(math.log10(window_s)) - 2, math.floor(math.log10(window_s)) + 1):
        ticks += [m * 10.0**e for m in (1, 2, 5) if 0.02 * window_s <= m * 10.0**e <= 0.7 * window_s]
    return ticks + [window_s]


def contour_levels(data: np.ndarray, levels: Sequence[float | None]) -> list[float]:
    """The levels a contour of ``data`` draws: those strictly between its least and greatest finite
    value (a level the map does not cross has no line; None: no such level)."""
    finite = data[np.isfinite(data)]
    if not finite.size:
        return []
    lo, hi = float(finite.min()), float(finite.max())
    return [float(v) for v in levels if v is not None and lo < v < hi]


def all_covered(pc: np.ndarray, tmax: np.ndarray) -> bool:
    """Whether every point of the cell is always covered: T_max = 0 s and P_c = 1 at every point."""
    ok = np.isfinite(pc) & np.isfinite(tmax)
    return bool(ok.any()) and float(np.nanmax(tmax)) == 0.0 and float(np.nanmin(pc)) == 1.0


def map_notes(pc: np.ndarray, tmax: np.ndarray, facts: MapFacts) -> dict[str, str | None]:
    """One line a map panel prints where its picture alone could mislead: a fully covered cell
    ("all covered"), a level the map does not cross (no line to see), or no map at all."""
    finite = np.isfinite(pc) & np.isfinite(tmax)
    if not finite.any():
        return {"tmax": "not computed", "pc": "not computed"}
    if all_covered(pc, tmax):
        return {"tmax": "all covered: T_max = 0 s at every point", "pc": "all covered: P_c = 1 at every point"}
    h = facts.hole_threshold
    lo, hi = float(np.nanmin(pc)), float(np.nanmax(pc))
    pc_note = f"no hole: P_c >= {h:g} at every point" if lo >= h else f"P_c < {h:g} at every point" if hi < h else None
    tmax_note = None
    if facts.t_th_s is not None:
        c, worst, least = facts.t_th_s, float(np.nanmax(tmax)), float(np.nanmin(tmax))
        tmax_note = (
            f"T_max <= T_th = {c:g} s at every point"
            if worst <= c
            else f"T_max > T_th = {c:g} s at every point"
            if least > c
            else None
        )
    return {"tmax": tmax_note, "pc": pc_note}


def facts_text(facts: MapFacts) -> str:
    """The title's line of numbers: ``average power 101.8 W, worst T_max 0 s, P4 (T_th = 1 s): feasible``
    (each left out where not known)."""
    parts = []
    if facts.power_w is not None:
        parts.append(f"average power {facts.power_w:.4g} W")
    if facts.tmax_worst_s is not None:
        parts.append(f"worst T_max {facts.tmax_worst_s:.4g} s")
    if facts.feasible is not None:
        who = facts.problem or "the problem"
        cap = f" (T_th = {facts.t_th_s:g} s)" if facts.t_th_s is not None else ""
        parts.append(f"{who}{cap}: {'feasible' if facts.feasible else 'INFEASIBLE'}")
    return ", ".join(parts)


def maps_title(curve: Curve, params: np.ndarray, facts: MapFacts) -> str:
    """The maps figure's title: the family and design (units included), then its numbers."""
    numbers = facts_text(facts)
    return f"{curve.name}: {_title(curve, params)}" + (f"\n{numbers}" if numbers else "")


def filled_to_rim(data: np.ndarray) -> np.ndarray:
    """``data`` with every non-finite pixel given its nearest finite pixel's value (none finite:
    unchanged). Drawn clipped to the rim, a pixel that straddles the rim shows its nearest grid point
    instead of the grid's staircase: the points exactly on the rim, (+-rho, 0) and (0, +-rho) on
    an odd grid, would otherwise stand out of the disk as single-pixel spikes (their neighbours
    along the rim lie outside it)."""
    from scipy import ndimage

    bad = ~np.isfinite(data)
    if bad.all() or not bad.any():
        return data
    idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
    return data[tuple(idx)]


def map_extent(rho: float, n: int) -> tuple[float, float, float, float]:
    """``imshow``'s extent of an (n, n) map on ``linspace(-rho, rho, n)``: each pixel centred on its
    grid point, so the outer pixels reach half a step beyond the rim (then clipped to it)."""
    half = rho / (n - 1)
    return (-rho - half, rho + half, -rho - half, rho + half)


MAP_STYLE = {"tmax": ("magma_r", "T_max: longest outage [s]"), "pc": ("viridis", "coverage probability P_c")}
"""Colour map and colour-bar label of each map."""
LEVEL_COLOURS = {"tmax": "tab:cyan", "pc": "tab:red"}
"""The colour of each map's contour (the cap on T_max, the hole threshold on P_c)."""


def _map_panel(
    fig: Any, ax: Any, kind: str, data: np.ndarray, rho_km: float, facts: MapFacts, note: str | None
) -> None:
    """One map: fixed colour limits, clipped to the rim (drawn), its level contoured and marked on
    the labelled colour bar, and ``note`` over it."""
    from matplotlib.patches import Circle

    cmap, label = MAP_STYLE[kind]
    im = ax.imshow(
        filled_to_rim(data),
        origin="lower",
        extent=map_extent(rho_km, data.shape[0]),
        cmap=cmap,
        norm=map_norm(kind, facts),
        interpolation="nearest",
    )
    rim = Circle((0.0, 0.0), rho_km, transform=ax.transData, facecolor="none", edgecolor="k", lw=1.0)
    im.set_clip_path(rim)
    ax.add_patch(rim)
    bar = fig.colorbar(
        im,
        ax=ax,
        shrink=0.85,
        label=label + (f"\n0 to the {facts.window_s:g} s window, square-root scale" if kind == "tmax" else ""),
    )
    if kind == "tmax":
        bar.set_ticks(tmax_ticks(facts.window_s))
    level = facts.t_th_s if kind == "tmax" else facts.hole_threshold
    drawn = contour_levels(data, [level])
    if drawn:
        axis = np.linspace(-rho_km, rho_km, data.shape[0])
        cs = ax.contour(axis, axis, filled_to_rim(data), levels=drawn, colors=LEVEL_COLOURS[kind], linewidths=1.2)
        cs.set_clip_path(rim)
        bar.add_lines(cs)
        what = f"T_th = {level:g} s (the cap)" if kind == "tmax" else f"P_c = {level:g} (hole threshold)"
        ax.plot([], [], color=LEVEL_COLOURS[kind], lw=1.2, label=what)
        ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    if note:
        ax.text(
            0.5,
            0.5,
            note,
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=9,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
        )
    ax.set_xlim(-rho_km * 1.04, rho_km * 1.04)
    ax.set_ylim(-rho_km * 1.04, rho_km * 1.04)
    ax.set_xlabel("x [km]")
    ax.set_ylabel("y [km]")


def maps_figure(curve: Curve, params: np.ndarray, pc: np.ndarray, tmax: np.ndarray, facts: MapFacts) -> Any:
    """The figure of :func:`plot_maps` (the caller closes it)."""
    rho = curve.scenario.rho / 1000.0
    notes = map_notes(pc, tmax, facts)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.9), constrained_layout=True)
    for ax, kind, data, label in (
        (axes[0], "tmax", tmax, "(a) $T_{max}$ [s]"),
        (axes[1], "pc", pc, "(b) coverage probability $P_c$"),
    ):
        _map_panel(fig, ax, kind, data, rho, facts, notes[kind])
        ax.set_title(label)
    fig.suptitle(maps_title(curve, params, facts), fontsize=11)
    return fig


def plot_maps(path: Path, curve: Curve, params: np.ndarray, pc: np.ndarray, tmax: np.ndarray, facts: MapFacts) -> None:
    """Two panels, (a) T_max in s and (b) P_c, NaN outside the cell, in the conventions of
    :class:`MapFacts`: fixed colour limits (:func:`map_limits`), the rim, the cap and the hole
    threshold contoured, notes where a picture alone misleads (:func:`map_notes`), and a title with
    the design and its numbers (:func:`maps_title`)."""
    fig = maps_figure(curve, params, pc, tmax, facts)
    save_figure(fig, path)
    plt.close(fig)


# ---- paths --------------------------------------------------------------------------------------
MAX_PATHS = 12
"""UAV paths a figure draws (evenly picked); every UAV's position at t = 0 is drawn either way."""
PATH_POINTS = 4_000_000
"""Positions (UAVs x samples) a path figure computes at most: many UAVs get fewer samples each."""
DENSE_SPACING = 0.05
"""Paths are dense when their lines, spread over the cell, would lie closer than this fraction of
rho on average (:func:`path_spacing`; about 15 pixels of a path figure): then, as the paper's Fig. 8,
one UAV's path over one leg is drawn, and the others by where they are at t = 0 and where they head."""
ARROW = 0.12
"""Length of a direction-of-flight arrow as a fraction of rho."""


def path_spacing(length_m: float, rho_m: float) -> float:
    """Mean distance in m between neighbouring lines of paths ``length_m`` long in all, spread over
    the cell of radius ``rho_m``: the cell's area over the length (inf for no length)."""
    return math.pi * rho_m**2 / length_m if length_m > 0 else math.inf


def path_length(xy: np.ndarray) -> float:
    """Length of the polyline(s) ``xy`` (..., T, 2) summed over all of them, in the units of ``xy``."""
    return float(np.nansum(np.hypot(*np.moveaxis(np.diff(xy, axis=-2), -1, 0))))


def uav_colours(count: int) -> list[Any]:
    """One distinct colour per drawn UAV (tab10, or tab20 beyond 10)."""
    cmap = plt.get_cmap("tab10" if count <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(count)]


def headings(xy: np.ndarray) -> np.ndarray:
    """(U, 2) unit vectors of each UAV's direction of flight at t = 0, from its first two distinct
    samples of ``xy`` (U, T, 2) (zeros for a UAV that does not move)."""
    step = xy[:, 1:, :] - xy[:, :1, :]
    size = np.hypot(step[..., 0], step[..., 1])
    first = np.argmax(size > 1e-9 * max(1.0, float(np.nanmax(np.abs(xy)))), axis=1)
    d = step[np.arange(len(xy)), first]
    n = np.hypot(d[:, 0], d[:, 1])
    return np.where(n[:, None] > 0, d / np.where(n > 0, n, 1.0)[:, None], 0.0)


def paths_figure(curve: Curve, params: np.ndarray, samples: int = 4000) -> Any:
    """The figure of :func:`plot_paths` (the caller closes it)."""
    s = curve.scenario
    rho = s.rho / 1000.0
    samples = max(2, min(samples, PATH_POINTS // s.N))
    design = curve.complete(torch.as_tensor(params, dtype=torch.float64)).reshape(1, -1)
    period = float(curve.period(design)[0])
    t = torch.linspace(0.0, period, samples, dtype=torch.float64)
    xy = curve.positions(design, t)[0].numpy() / 1000.0
    shown = np.unique(np.linspace(0, xy.shape[0] - 1, min(xy.shape[0], MAX_PATHS)).round().astype(int))
    colours = uav_colours(len(shown))
    dense = path_spacing(path_length(xy[shown]), rho) < DENSE_SPACING * rho
    fig, ax = plt.subplots(figsize=(7.4, 5.4), constrained_layout=True)
    edge = np.linspace(0, 2 * np.pi, 361)
    ax.plot(rho * np.cos(edge), rho * np.sin(edge), "k--", lw=0.8, label="cell edge")
    if dense:  # one leg of the first drawn UAV, from its own start T_i
        leg = min(period, float(curve.tau_of(design)[0]))
        start = float(curve.uav_schedule(design)[0][0, shown[0]])
        tl = start + torch.linspace(0.0, leg, samples, dtype=torch.float64)
        one = curve.positions(design, tl)[0, shown[0]].numpy() / 1000.0
        ax.plot(
            one[:, 0], one[:, 1], lw=0.7, color=colours[0], label=f"one leg of UAV {shown[0] + 1}'s path ({leg:g} s)"
        )
    heads = headings(xy[shown])
    for c, i, h in zip(colours, shown, heads):
        if not dense:
            ax.plot(xy[i, :, 0], xy[i, :, 1], lw=0.9, color=c, alpha=0.8)
        ax.plot(xy[i, 0, 0], xy[i, 0, 1], "o", color=c, mec="k", ms=6, zorder=5, label=f"UAV {i + 1}")
        if h.any():
            ax.annotate(
                "",
                xy=tuple(xy[i, 0] + ARROW * rho * h),
                xytext=tuple(xy[i, 0]),
                zorder=6,
                arrowprops={"arrowstyle": "-|>", "color": c, "lw": 1.6, "shrinkA": 0, "shrinkB": 0},
            )
    if len(shown) < xy.shape[0]:
        ax.plot(xy[:, 0, 0], xy[:, 0, 1], ".", color="0.4", ms=2, label="every UAV at t = 0")
    reach = max(1.08 * rho, 1.02 * float(np.nanmax(np.abs(xy))) if np.isfinite(xy).any() else 0.0)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x [km]")
    ax.set_ylabel("y [km]")
    some = f", {len(shown)} of {xy.shape[0]} UAVs" if len(shown) < xy.shape[0] else ""
    what = "dense paths: one leg drawn" if dense else f"paths over {period:g} s"
    ax.set_title(
        f"{curve.name}: {_title(curve, params)}\n{what}{some}; dots: t = 0, arrows: direction of flight", fontsize=9
    )
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


def plot_paths(path: Path, curve: Curve, params: np.ndarray, samples: int = 4000) -> None:
    """The UAV paths over one period (at most :data:`MAX_PATHS`, evenly picked, of N), each UAV in its
    own colour with a dot at t = 0 and an arrow along its direction of flight; dense paths
    (:data:`DENSE_SPACING`) as one leg of one UAV. The cell edge, and every UAV's position at t = 0
    where not all are drawn; the work is bounded for any N; the axes span the cell (and any path
    beyond it), so paths of designs side by side share one scale."""
    fig = paths_figure(curve, params, samples)
    save_figure(fig, path)
    plt.close(fig)


# ---- convergence and training curves ------------------------------------------------------------
MARKERS_UP_TO = 40
"""A curve of at most this many points gets a marker at each (a short run's few points stay visible)."""
LOG_SPAN = 5.0
"""A panel of positive values spanning more than this factor is drawn on a log scale."""


@dataclass(frozen=True)
class BestSoFar:
    """A solver's best so far after each improvement (a tracker's trace), by what the problem ranks it
    on (:attr:`~uavrl.problems.TracePoint.ranked`), split at the first feasible best."""

    evaluations: np.ndarray
    """(n,) objective evaluations spent when the best improved (rising)."""
    value: np.ndarray
    """(n,) what the problem ranked that best on after feasibility (:meth:`Problem.ranked_on`'s unit;
    NaN: not known)."""
    feasible: np.ndarray
    """(n,) bool: whether that best was feasible (False, then True: feasible designs rank first)."""
    total: int
    """Evaluations spent in all (the curve runs to here)."""

    @property
    def first_feasible(self) -> int | None:
        """The evaluation at which the best first became feasible (None: never)."""
        return int(self.evaluations[self.feasible][0]) if self.feasible.any() else None


def best_so_far(trace: Sequence[Any]) -> BestSoFar:
    """The :class:`BestSoFar` of a tracker's ``trace`` (its :class:`~uavrl.problems.TracePoint`
    points, in order). Within each phase (before and after the first feasible best) the value never grows: the
    problem's order puts every feasible design first and ranks each phase on one number."""
    ev = np.array([t.evaluations for t in trace], dtype=np.int64)
    value = np.array([math.nan if t.ranked is None else t.ranked for t in trace], dtype=float)
    feasible = np.array([bool(t.feasible) for t in trace], dtype=bool)
    return BestSoFar(ev, value, feasible, int(ev[-1]) if ev.size else 0)


def log_if_wide(ax: Any, values: np.ndarray) -> None:
    """A log y scale where the finite values are positive and span more than :data:`LOG_SPAN`."""
    v = values[np.isfinite(values)]
    if v.size and v.min() > 0 and v.max() / v.min() > LOG_SPAN:
        ax.set_yscale("log")
        ticks = log_ticks(*(float(y) for y in ax.get_ylim()))  # the axis's range, its margins included
        ax.set_yticks(ticks, labels=[tick_label(t) for t in ticks])
        ax.minorticks_off()


def _note(ax: Any, text: str) -> None:
    """``text`` in the middle of an empty (or partly empty) panel."""
    ax.text(
        0.5,
        0.5,
        text,
        transform=ax.transAxes,
        ha="center",
        va="center",
        fontsize=9,
        wrap=True,
        bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
    )


def _steps(ax: Any, x: np.ndarray, y: np.ndarray, end: float, **style: Any) -> bool:
    """The best so far as a step curve: each finite value held from its x to the next (the last to
    ``end``), markers where few; False when no value is finite (nothing drawn)."""
    ok = np.isfinite(y)
    if not ok.any():
        return False
    x, y = x[ok].astype(float), y[ok]
    held = (np.append(x, end), np.append(y, y[-1])) if end > x[-1] else (x, y)
    ax.step(*held, where="post", lw=1.6, **style)
    if x.size <= MARKERS_UP_TO:
        ax.plot(x, y, "o", ms=4, color=ax.lines[-1].get_color())
    return True


def convergence_figure(trace: Sequence[Any], problem: Any, title: str) -> Any:
    """The figure of :func:`plot_best_so_far` (the caller closes it)."""
    b = best_so_far(trace)
    phases = [f for f in (False, True) if (b.feasible == f).any()] or [True]
    fig, axes = plt.subplots(
        len(phases), 1, figsize=(7.0, 2.0 + 2.4 * len(phases)), sharex=True, constrained_layout=True, squeeze=False
    )
    first = b.first_feasible
    cap = problem.describe().get("t_th_s")
    for ax, feasible in zip(axes[:, 0], phases):
        name, unit = problem.ranked_on(feasible)
        rows = b.feasible == feasible
        end = b.total if feasible or first is None else first
        what = (
            "feasible"
            if feasible
            else "infeasible, before the first feasible"
            if first is not None
            else f"infeasible: none met the constraints in {b.total} evaluations"
        )
        last = b.value[rows][np.isfinite(b.value[rows])]
        reached = f", {last[-1]:.5g} {unit} at the end" if last.size and (feasible or first is None) else ""
        drawn = _steps(ax, b.evaluations[rows], b.value[rows], end, label=f"best so far ({what}{reached})")
        if not b.evaluations.size:
            _note(ax, "no design was evaluated")
        elif not drawn:
            _note(ax, f"no finite {name} (a UAV at rest has infinite power)")
        if not feasible and unit == "s" and cap is not None:
            ax.axhline(cap, color="tab:cyan", ls="--", lw=1.2, label=f"T_th = {cap:g} s (the cap)")
        if first is not None and len(phases) > 1:
            ax.axvline(first, color="tab:green", ls=":", lw=1.4, label=f"first feasible: evaluation {first}")
        log_if_wide(ax, b.value[rows])
        ax.set_ylabel(f"{name} [{unit}]" if feasible else f"{name} [{unit}]\n(before the first feasible)")
        ax.grid(alpha=0.3)
        if drawn:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("objective evaluations")
    axes[-1, 0].set_xlim(0, max(b.total, 1) * 1.02)
    fig.suptitle(title, fontsize=10)
    return fig


def plot_best_so_far(path: Path, trace: Sequence[Any], problem: Any, title: str) -> None:
    """``convergence.png`` of every solver: the best so far in the problem's order (:func:`best_so_far`)
    against objective evaluations, so it never gets worse; a problem whose best was infeasible first
    (P4 before any design meets the cap) gets a panel for that phase (what the order ranked it on:
    P4's least worst T_max in s, with the cap) above the feasible one (the objective, P4's power in
    W), with the evaluation where the best first became feasible marked on both."""
    fig = convergence_figure(trace, problem, title)
    save_figure(fig, path)
    plt.close(fig)


Series = Sequence[tuple[float, float]]
"""(frames, value) points of one training metric, in order."""


def _xy(points: Series) -> tuple[np.ndarray, np.ndarray]:
    if not points:
        return np.zeros(0), np.zeros(0)
    x, y = (np.array(c, dtype=float) for c in zip(*points))
    return x, y


def _line(ax: Any, points: Series, **style: Any) -> bool:
    """One metric against frames: a line, with markers where few points; False: no finite point."""
    x, y = _xy(points)
    ok = np.isfinite(y)
    if not ok.any():
        return False
    ax.plot(x[ok], y[ok], marker="o" if ok.sum() <= MARKERS_UP_TO else None, ms=4, lw=1.3, **style)
    return True


def training_figure(
    history: Mapping[str, Series], problem: Any, title: str, total_frames: int, notes: Mapping[str, str] | None = None
) -> Any:
    """The figure of :func:`plot_training` (the caller closes it)."""
    notes = notes or {}
    groups = [k for k in history if k.startswith("loss/")]
    rows = -(-(3 + max(1, len(groups))) // 2)  # reward, greedy objective, the losses, feasibility: two a row
    fig, axes = plt.subplots(rows, 2, figsize=(11.0, 3.0 * rows), constrained_layout=True, sharex=True, squeeze=False)
    panels = list(axes.flat)
    ax = panels.pop(0)
    a = _line(ax, history.get("train/episode_reward", ()), label="training episodes (with exploration noise)")
    b = _line(ax, history.get("eval/reward", ()), label="greedy episodes", color="tab:orange")
    if a or b:
        ax.legend(fontsize=7)
    if not a:
        _note(ax, notes.get("train/episode_reward", "no training episode ended"))
    ax.set_ylabel("episode reward (sum)")
    ax.set_title("(a) episode reward", fontsize=9)

    ax = panels.pop(0)
    x, y = _xy(history.get("eval/objective", ()))
    ok = _xy(history.get("eval/feasible", ()))[1]
    feas = ok > 0.5 if ok.size == y.size else np.ones(y.size, bool)
    fin = np.isfinite(y)
    if fin.any():
        ax.plot(x[fin], y[fin], lw=1.0, color="0.6")
        ax.plot(x[fin & feas], y[fin & feas], "o", ms=5, color="tab:orange", label="feasible")
        ax.plot(x[fin & ~feas], y[fin & ~feas], "o", ms=5, mfc="none", color="tab:red", label="infeasible")
        ax.legend(fontsize=7)
        log_if_wide(ax, y)
    else:
        _note(ax, notes.get("eval/objective", "no greedy episode"))
    ax.set_ylabel(f"objective [{problem.unit}]")
    ax.set_title("(b) the greedy episode's final design", fontsize=9)

    for i, key in enumerate(groups or ["loss/"]):
        ax = panels.pop(0)
        pts = history.get(key, ())
        if _line(ax, pts, color=f"C{2 + i}"):
            log_if_wide(ax, _xy(pts)[1])
        else:
            _note(ax, notes.get("loss/", "no gradient update"))
            ax.set_yticks([])
        name = key.split("/", 1)[1] or "losses"
        ax.set_ylabel(f"{name} loss" if groups else name)
        ax.set_title(
            f"({chr(ord('c') + i)}) {name} loss: mean over a batch's updates" if groups else "(c) losses", fontsize=9
        )

    ax = panels.pop(0)
    x, y = _xy(history.get("train/best_feasible", ()))
    if y.size:
        ax.step(x, y, where="post", lw=3.0, alpha=0.6, color="tab:green", label="best so far (1: feasible)")
    a = _line(ax, history.get("train/feasible_share", ()), color="tab:blue", label="share of the batch's designs")
    if a or y.size:
        ax.legend(fontsize=7)
    else:
        _note(ax, "no batch collected")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("feasible")
    ax.set_title(f"({chr(ord('c') + max(1, len(groups)))}) feasibility ({problem.name})", fontsize=9)
    for ax in panels:
        ax.set_visible(False)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.set_xlim(0, max(total_frames, 1) * 1.02)
    for ax in axes[-1]:
        ax.set_xlabel("frames (environment steps x designs)")
    if panels:  # the bottom right panel is hidden: label the x axis of the one above it
        axes[-2, -1].xaxis.set_tick_params(labelbottom=True)
        axes[-2, -1].set_xlabel("frames (environment steps x designs)")
    fig.suptitle(title, fontsize=10)
    return fig


def plot_training(
    path: Path,
    history: Mapping[str, Series],
    problem: Any,
    title: str,
    total_frames: int,
    notes: Mapping[str, str] | None = None,
) -> None:
    """``learning_curve.png`` of ``uavrl.train``, against frames: (a) the episode reward of training
    episodes (``train/episode_reward``) and of the greedy ones (``eval/reward``); (b) the objective of
    the greedy episode's final design (``eval/objective``, hollow where infeasible); one panel per
    loss group (``loss/critic``, ``loss/actor``, ...: the mean over a batch's updates); and the
    feasibility of the best so far (``train/best_feasible``) with the share of each batch's designs
    that are feasible (``train/feasible_share``). A panel with nothing to draw says why
    (``notes``, by metric: ``loss/`` for every loss)."""
    fig = training_figure(history, problem, title, total_frames, notes)
    save_figure(fig, path)
    plt.close(fig)


# ---- log colour scales (the plan's heat maps, the scan's landscape) -----------------------------------------------------
FENCE = 1.5
"""Tukey's fences: a robust colour scale spans the values but at most this many interquartile ranges
(of their logarithms) beyond the quartiles (the 25th and 75th percentiles), so a few far values (two
huge cells among tens) take its end colours, marked by the colour bar's arrows, instead of squashing
the rest into one colour."""


def robust_log_limits(values: Sequence[float]) -> tuple[float, float]:
    """Limits of a log colour scale over the positive finite ``values``: their least and greatest,
    narrowed to Tukey's fences (:data:`FENCE`) on their logarithms (all equal: 10 % either side),
    rounded outward to two significant digits (a tick at each end); none: 100 to 1000 (an empty map's scale)."""
    v = np.log10(np.asarray([x for x in values if math.isfinite(x) and x > 0], dtype=float))
    if not v.size:
        return 100.0, 1000.0
    q1, q3 = np.percentile(v, [25.0, 75.0])
    lo = 10.0 ** max(float(v.min()), q1 - FENCE * (q3 - q1))
    hi = 10.0 ** min(float(v.max()), q3 + FENCE * (q3 - q1))
    if hi <= lo * (1 + 1e-12):
        lo, hi = lo / 1.1, hi * 1.1
    return _two_digits(lo, up=False), _two_digits(hi, up=True)


def _two_digits(x: float, up: bool) -> float:
    """``x`` > 0 rounded outward (``up``: to the next, else the previous) to two significant digits."""
    q = 10.0 ** (math.floor(math.log10(x)) - 1)
    return float((math.ceil(x / q - 1e-9) if up else math.floor(x / q + 1e-9)) * q)


def log_norm(values: Sequence[float]) -> tuple[Any, str]:
    """The log norm of ``values``' robust limits (:func:`robust_log_limits`) and the colour bar's
    ``extend`` (``min``, ``max``, ``both``, ``neither``): which ends have values beyond them."""
    from matplotlib.colors import LogNorm

    lo, hi = robust_log_limits(values)
    beyond = (any(v < lo * (1 - 1e-9) for v in values), any(v > hi * (1 + 1e-9) for v in values))
    return LogNorm(vmin=lo, vmax=hi), {(True, True): "both", (True, False): "min", (False, True): "max"}.get(
        beyond, "neither"
    )


def log_ticks(lo: float, hi: float) -> list[float]:
    """Major ticks of a log scale from ``lo`` to ``hi`` (0 < lo <= hi): the 1-2-5 values between
    them, or the 1, 1.5, 2, 3, ..., 9 x 10^k where those are fewer than three; fewer still: with the
    two ends (two significant digits)."""
    if not 0 < lo <= hi:
        raise ValueError(f"log_ticks needs 0 < lo <= hi, got {lo!r}, {hi!r}")
    decades = range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
    for mantissas in ((1, 2, 5), (1, 1.5, 2, 3, 4, 5, 6, 7, 8, 9)):
        ticks = [
            m * 10.0**e
            for e in decades
            for m in mantissas
            if lo <= m * 10.0**e * (1 + 1e-9) and m * 10.0**e <= hi * (1 + 1e-9)
        ]
        if len(ticks) >= 3:
            return ticks
    return sorted({float(f"{lo:.2g}"), *ticks, float(f"{hi:.2g}")})


def tick_label(x: float) -> str:
    """A log scale's tick in at most four characters or so: ``200``, ``1500``, ``20k``, ``3M``."""
    return f"{x:g}" if x < 1e4 else (f"{x / 1e3:g}k" if x < 1e6 else f"{x / 1e6:g}M")


def log_colour_bar(fig: Any, axes: Any, cmap: Any, norm: Any, extend: str, label: str) -> Any:
    """A log colour bar (powers in W, objectives) for ``norm`` (:func:`log_norm`): readable major ticks
    (:func:`log_ticks`, :func:`tick_label`), no minor ones, arrows at the ends with values beyond."""
    bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.8, label=label, extend=extend)
    ticks = log_ticks(norm.vmin, norm.vmax)
    bar.set_ticks(ticks, labels=[tick_label(t) for t in ticks])
    bar.ax.minorticks_off()
    return bar
