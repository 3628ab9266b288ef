"""Figures in the style of the paper's Figs. 1-2: T_max and P_c heat maps, and the UAV paths."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from uavrl.physics import Curve  # noqa: E402


def save_figure(fig: object, path: Path) -> None:
    """Write ``fig`` as a PNG to ``path`` atomically (a link at ``path`` is replaced, never written through)."""
    import io

    from uavrl.runs import atomic_write

    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format="png")
    atomic_write(Path(path), buf.getvalue())


TITLE_PARAMS = 6
"""A design of more parameters is named in a title by its period and size only (the numbers are in
the run's results)."""


def _title(curve: Curve, params: np.ndarray) -> str:
    if len(params) > TITLE_PARAMS:
        return f"{len(params)} parameters, tau={float(params[curve.tau_index]):g} s"
    return ", ".join(f"{n}={v:g}" for n, v in zip(curve.param_names, params))


def plot_maps(path: Path, curve: Curve, params: np.ndarray, pc: np.ndarray, tmax: np.ndarray) -> None:
    """Two panels: (a) T_max heat map in s, (b) coverage-probability heat map; NaN outside the cell."""
    rho = curve.scenario.rho / 1000.0
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    for ax, data, label, cmap in (
        (axes[0], tmax, "(a) $T_{max}$ [s]", "magma_r"),
        (axes[1], pc, "(b) coverage probability $P_c$", "viridis"),
    ):
        im = ax.imshow(data, origin="lower", extent=(-rho, rho, -rho, rho), cmap=cmap, interpolation="nearest")
        ax.set_title(label)
        ax.set_xlabel("x [km]")
        ax.set_ylabel("y [km]")
        fig.colorbar(im, ax=ax, shrink=0.85)
    fig.suptitle(f"{curve.name}: {_title(curve, params)}")
    save_figure(fig, path)
    plt.close(fig)


MAX_PATHS = 12
"""UAV paths a figure draws (evenly picked); every UAV's position at t = 0 is drawn either way."""
PATH_POINTS = 4_000_000
"""Positions (UAVs x samples) a path figure computes at most: many UAVs get fewer samples each."""


def plot_paths(path: Path, curve: Curve, params: np.ndarray, samples: int = 4000) -> None:
    """The UAV paths over one period (at most :data:`MAX_PATHS`, evenly picked, of N), with the
    cell edge and every UAV's position at t = 0; the work is bounded for any N."""
    s = curve.scenario
    samples = max(2, min(samples, PATH_POINTS // s.N))
    period = float(curve.period(curve.complete(torch.as_tensor(params, dtype=torch.float64)))[0])
    t = torch.linspace(0.0, period, samples, dtype=torch.float64)
    xy = curve.positions(torch.as_tensor(params, dtype=torch.float64)[None], t)[0].numpy() / 1000.0
    fig, ax = plt.subplots(figsize=(5.6, 5.6), constrained_layout=True)
    edge = np.linspace(0, 2 * np.pi, 361)
    ax.plot(s.rho / 1000 * np.cos(edge), s.rho / 1000 * np.sin(edge), "k--", lw=0.8, label="cell edge")
    shown = np.unique(np.linspace(0, xy.shape[0] - 1, min(xy.shape[0], MAX_PATHS)).round().astype(int))
    for i in shown:
        (line,) = ax.plot(xy[i, :, 0], xy[i, :, 1], lw=0.9, label=f"UAV {i + 1}")
        ax.plot(xy[i, 0, 0], xy[i, 0, 1], "o", color=line.get_color(), ms=5)
    if len(shown) < xy.shape[0]:
        ax.plot(xy[:, 0, 0], xy[:, 0, 1], ".", color="0.4", ms=2, label="every UAV at t = 0")
    ax.set_aspect("equal")
    ax.set_xlabel("x [km]")
    ax.set_ylabel("y [km]")
    some = f" ({len(shown)} of {xy.shape[0]} UAVs)" if len(shown) < xy.shape[0] else ""
    ax.set_title(f"{curve.name} paths over {period:g} s{some}: {_title(curve, params)}", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    save_figure(fig, path)
    plt.close(fig)


def plot_learning_curve(path: Path, points: list[tuple[int, float]], ylabel: str) -> None:
    """Best objective so far (a step curve) against objective evaluations."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    if points:
        x, y = (np.array(c, dtype=float) for c in zip(*points))
        ok = np.isfinite(y)
        ax.step(x[ok], y[ok], where="post", lw=1.6, label="best so far")
        pos = y[ok]
        if pos.size and pos.min() > 0 and pos.max() / pos.min() > 20:
            ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel(ylabel)
    ax.legend()
    save_figure(fig, path)
    plt.close(fig)
