"""Figures of the reproduction report: Fig. 12 (the energy-outage trade-off) for each family."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

LEGEND_COLUMNS = 3
"""Columns of the figure's one legend below the panels (about 14 entries: the fronts, the bounds, P4's
answers, the paper's points); each panel's own numbers are in a box in its corner (:func:`front_notes`)."""
PAIR_LABEL = "paper's number to our evaluation of its design (dotted)"
"""The legend's entry of the dotted line joining each paper point as reported to the same design as
uavrl evaluates it (which X is which row's: the row's label is at the circle)."""
LABEL_LEFT_OF = 0.5
"""A paper point's label goes to the left of a circle beyond this fraction of the window (s / s), so
that labels at T_max = window stay inside the panel."""


def plot_tradeoff(
    path: Path, tradeoff: dict[str, Any], bounds: dict[str, Any] | None = None, free_form: dict[str, Any] | None = None
) -> None:
    """Fig. 12 (:func:`tradeoff_figure`) as a PNG at ``path``."""
    from uavrl.reporting.plots import plt, save_figure

    fig = tradeoff_figure(tradeoff, bounds, free_form)
    save_figure(fig, path)
    plt.close(fig)


def tradeoff_figure(
    tradeoff: dict[str, Any], bounds: dict[str, Any] | None = None, free_form: dict[str, Any] | None = None
) -> Any:
    """One panel per family: every design of the dense scan, its front, NSGA-II's front, NSGA-II's
    front with tau searched, the free-form family's front (``free_form``, in every panel), the
    cheapest design of the dense scan and TD3's solution of P4 at each cap T_th, the paper's points
    (as reported and as our physics evaluates their designs, joined by a dotted line), the caps no
    design of the box can meet (shaded), the level-flight floor and the static covering bound.
    One legend for all panels below them (:data:`LEGEND_COLUMNS`); each panel's numbers (the
    fronts' points and what they were picked from) in a box in its corner (:func:`front_notes`).
    The caller closes the figure."""
    from uavrl.reporting.plots import plt

    curves = list(tradeoff)
    fig, axes = plt.subplots(1, len(curves), figsize=(6.6 * len(curves), 6.8), layout="constrained", squeeze=False)
    for ax, curve in zip(axes[0], curves):
        t = tradeoff[curve]
        pts = t.get("dense_points")
        if pts is not None:
            ok = np.isfinite(pts["power_w"])
            ax.scatter(pts["tmax_s"][ok], pts["power_w"][ok], s=3, c="0.82", label="dense scan: every design", zorder=1)
        dense = t.get("dense")
        if dense:
            f = dense["front"]
            ax.step(
                [p["tmax_worst_s"] for p in f],
                [p["avg_power_w"] for p in f],
                where="post",
                color="k",
                lw=1.6,
                label="dense front",
                zorder=3,
            )
            least = f[0]["tmax_worst_s"]
            if least > 0:
                ax.axvspan(0, least, color="C3", alpha=0.10, label="caps T_th no design of the dense scan meets")
        nsga = t.get("nsga2")
        if nsga:
            f = nsga["front"]
            ax.plot(
                [p["tmax_worst_s"] for p in f],
                [p["avg_power_w"] for p in f],
                "s",
                ms=4,
                mfc="none",
                color="C0",
                label="NSGA-II front",
                zorder=4,
            )
        free = t.get("nsga2_tau")
        if free and free["front"]:
            f = free["front"]
            ax.step(
                [p["tmax_worst_s"] for p in f],
                [p["avg_power_w"] for p in f],
                where="post",
                color="C3",
                lw=1.4,
                marker="o",
                ms=3,
                label="NSGA-II front, tau searched",
                zorder=4,
            )
        if free_form and free_form["front"]:
            f = free_form["front"]
            ax.step(
                [p["tmax_worst_s"] for p in f],
                [p["avg_power_w"] for p in f],
                where="post",
                color="C5",
                lw=1.2,
                marker="*",
                ms=8,
                label="free-form (fourier) front, tau searched",
                zorder=5,
            )
        _bounds(ax, bounds or {})
        for i, s in enumerate(t.get("p4", [])):
            if s.get("dense"):
                ax.plot(
                    s["dense"]["tmax_worst_s"],
                    s["dense"]["avg_power_w"],
                    "D",
                    color="k",
                    ms=6,
                    zorder=5,
                    label="P4 at each cap T_th (dotted): cheapest of the dense scan" if i == 0 else None,
                )
            if s.get("td3"):
                ok = s["td3"]["feasible"]
                ax.plot(
                    s["td3"]["tmax_worst_s"],
                    s["td3"]["avg_power_w"],
                    "^",
                    color="C2",
                    ms=7,
                    zorder=6,
                    mfc="C2" if ok else "none",
                    label=("P4 TD3 at each T_th" + ("" if ok else " (hollow: breaks T_th at the report resolution)"))
                    if i == 0
                    else None,
                )
            ax.axvline(s["t_th_s"], color="C2", ls=":", lw=0.8, zorder=2)
        window = t.get("window_s", 1000.0)
        for j, p in enumerate(t.get("paper", [])):
            ax.plot(
                p["paper"]["tmax_s"],
                p["paper"]["power_w"],
                "X",
                color="C1",
                ms=10,
                mec="k",
                zorder=7,
                label="paper (as reported)" if j == 0 else None,
            )
            ax.plot(
                p["ours"]["tmax_s"],
                p["ours"]["power_w"],
                "o",
                color="C1",
                ms=8,
                mfc="none",
                zorder=7,
                label="paper's design, our evaluation" if j == 0 else None,
            )
            ax.plot(
                [p["paper"]["tmax_s"], p["ours"]["tmax_s"]],
                [p["paper"]["power_w"], p["ours"]["power_w"]],
                ":",
                color="C1",
                lw=1.0,
                zorder=6,
                label=PAIR_LABEL if j == 0 else None,
            )
            right = p["ours"]["tmax_s"] > LABEL_LEFT_OF * window  # near the right edge: the label to the left
            ax.annotate(
                p["label"],
                (p["ours"]["tmax_s"], p["ours"]["power_w"]),
                fontsize=7,
                xytext=(-4, 4) if right else (4, 4),
                ha="right" if right else "left",
                textcoords="offset points",
            )
        ax.set_yscale("log")
        shown = [p["avg_power_w"] for k in ("dense", "nsga2", "nsga2_tau") for p in (t.get(k) or {}).get("front", [])]
        shown += [bounds["floor_w"]] if bounds and bounds.get("floor_w") else []
        shown += [p["avg_power_w"] for p in (free_form or {}).get("front", [])]
        shown += [p[w]["power_w"] for p in t.get("paper", []) for w in ("paper", "ours")]
        if shown:  # the fronts and the paper's points, not the far tail of the dense scan, set the scale
            ax.set_ylim(0.9 * min(shown), 2.5 * max(shown))
        ax.set_xscale("symlog", linthresh=10.0, linscale=0.6)
        ax.set_xlim(-1, window * 1.1)
        ax.set_xlabel("worst T_max over the cell [s]")
        ax.set_ylabel("average power [W]")
        ax.set_title(f"{curve}: energy-outage trade-off (report resolution)", fontsize=10)
        notes = front_notes(t, free_form)
        if notes:
            ax.text(
                0.98,
                0.98,
                "\n".join(notes),
                transform=ax.transAxes,
                ha="right",
                va="top",
                fontsize=7,
                bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
                zorder=8,
            )
    entries: dict[str, Any] = {}
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    if entries:  # a partial reproduction may have nothing to draw yet
        fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncol=LEGEND_COLUMNS, fontsize=8)
    fig.suptitle("Fig. 12 and beyond: the energy-outage trade-off for each family")
    return fig


def front_notes(t: dict[str, Any], free_form: dict[str, Any] | None = None) -> list[str]:
    """A panel's numbers: each front's points of what it was picked from (the dense scan's designs,
    the evaluations), NSGA-II's hypervolume against the dense front's, and the least worst T_max of
    the dense scan (below it, no cap is met)."""
    out = []
    dense = t.get("dense")
    if dense and dense["front"]:
        out.append(f"dense front: {len(dense['front'])} of {dense['evaluations']} designs")
        least = dense["front"][0]["tmax_worst_s"]
        if least > 0:
            out.append(f"no design of the dense scan below T_max = {least:.3g} s")
    nsga = t.get("nsga2")
    if nsga:
        hv = f", HV {100 * nsga['hv_ratio']:.3f} % of the dense front's" if nsga.get("hv_ratio") is not None else ""
        out.append(f"NSGA-II front: {len(nsga['front'])} of {nsga['evaluations']} evaluations{hv}")
    for name, run in (("NSGA-II, tau searched", t.get("nsga2_tau")), ("free-form, tau searched", free_form)):
        if run and run["front"]:
            out.append(f"{name}: {len(run['front'])} of {run['evaluations']} evaluations")
    return out


def _bounds(ax: Any, bounds: dict[str, Any]) -> None:
    """The level-flight floor (no closed flight averages less) and the static covering bound: where N
    disks of the coverage radius cannot cover the cell, T_max = 0 is shaded as certified impossible."""
    floor = bounds.get("floor_w")
    if floor:
        ax.axhline(floor, color="C4", ls="--", lw=1.0, zorder=2, label=f"level-flight floor {floor:.2f} W")
    cover = bounds.get("covering") or {}
    if cover.get("tmax_zero_impossible"):
        ax.axvspan(
            -1,
            0.5,
            color="C4",
            alpha=0.25,
            zorder=1,
            label=f"T_max = 0 certified impossible ({cover['uavs']} disks of R cannot cover the cell)",
        )
    elif cover:
        ax.plot(
            [],
            [],
            " ",
            label=f"T_max = 0 not excluded ({cover['uavs']} disks of R = "
            f"{cover['coverage_radius_ratio']:.3f} rho can cover the cell)",
        )
