"""Figures of the reproduction report: Fig. 12 (the energy-outage trade-off) for each family."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def plot_tradeoff(path: Path, tradeoff: dict[str, Any], bounds: dict[str, Any] | None = None,
                  free_form: dict[str, Any] | None = None) -> None:
    """One panel per family: every design of the dense scan, its front, NSGA-II's front, NSGA-II's
    front with tau searched, the free-form family's front (``free_form``, in every panel), the
    cheapest design of the dense scan and TD3's solution of P4 at each cap T_th, the paper's points (as reported and as our physics evaluates their designs), the caps
    no design of the box can meet (shaded), the level-flight floor and the static covering bound."""
    from uavrl.plots import plt

    curves = list(tradeoff)
    fig, axes = plt.subplots(1, len(curves), figsize=(6.6 * len(curves), 7.4), constrained_layout=True, squeeze=False)
    for ax, curve in zip(axes[0], curves):
        t = tradeoff[curve]
        pts = t.get("dense_points")
        if pts is not None:
            ok = np.isfinite(pts["power_w"])
            ax.scatter(pts["tmax_s"][ok], pts["power_w"][ok], s=3, c="0.82", label="dense scan (every design)", zorder=1)
        dense = t.get("dense")
        if dense:
            f = dense["front"]
            ax.step([p["tmax_worst_s"] for p in f], [p["avg_power_w"] for p in f], where="post", color="k", lw=1.6,
                    label=f"dense front ({dense['evaluations']} designs)", zorder=3)
            least = f[0]["tmax_worst_s"]
            if least > 0:
                ax.axvspan(0, least, color="C3", alpha=0.10, label=f"T_th < {least:g} s: no design of the dense scan")
        nsga = t.get("nsga2")
        if nsga:
            f = nsga["front"]
            ax.plot([p["tmax_worst_s"] for p in f], [p["avg_power_w"] for p in f], "s", ms=4, mfc="none", color="C0",
                    label=f"NSGA-II front ({nsga['evaluations']} evaluations, HV {100 * (nsga.get('hv_ratio') or 0):.3f} % of the dense front's)",
                    zorder=4)
        free = t.get("nsga2_tau")
        if free and free["front"]:
            f = free["front"]
            ax.step([p["tmax_worst_s"] for p in f], [p["avg_power_w"] for p in f], where="post", color="C3", lw=1.4,
                    marker="o", ms=3, label=f"NSGA-II front, tau searched ({free['evaluations']} evaluations)", zorder=4)
        if free_form and free_form["front"]:
            f = free_form["front"]
            ax.step([p["tmax_worst_s"] for p in f], [p["avg_power_w"] for p in f], where="post", color="C5", lw=1.2,
                    marker="*", ms=8, label=f"free-form (fourier) front, tau searched ({free_form['evaluations']} "
                                            "evaluations)", zorder=5)
        _bounds(ax, bounds or {})
        for i, s in enumerate(t.get("p4", [])):
            if s.get("dense"):
                ax.plot(s["dense"]["tmax_worst_s"], s["dense"]["avg_power_w"], "D", color="k", ms=6, zorder=5,
                        label="P4 at each T_th: cheapest of the dense scan" if i == 0 else None)
            if s.get("td3"):
                ok = s["td3"]["feasible"]
                ax.plot(s["td3"]["tmax_worst_s"], s["td3"]["avg_power_w"], "^", color="C2", ms=7, zorder=6,
                        mfc="C2" if ok else "none",
                        label=("P4 TD3 at each T_th" + ("" if ok else " (hollow: breaks T_th at the report resolution)"))
                        if i == 0 else None)
            ax.axvline(s["t_th_s"], color="C2", ls=":", lw=0.8, zorder=2)
        for j, p in enumerate(t.get("paper", [])):
            ax.plot(p["paper"]["tmax_s"], p["paper"]["power_w"], "X", color="C1", ms=10, mec="k", zorder=7,
                    label="paper (as reported)" if j == 0 else None)
            ax.plot(p["ours"]["tmax_s"], p["ours"]["power_w"], "o", color="C1", ms=8, mfc="none", zorder=7,
                    label="paper's design, our evaluation" if j == 0 else None)
            ax.annotate(p["label"], (p["ours"]["tmax_s"], p["ours"]["power_w"]), fontsize=7, xytext=(4, 4),
                        textcoords="offset points")
        ax.set_yscale("log")
        shown = [p["avg_power_w"] for k in ("dense", "nsga2", "nsga2_tau") for p in (t.get(k) or {}).get("front", [])]
        shown += [bounds["floor_w"]] if bounds and bounds.get("floor_w") else []
        shown += [p["avg_power_w"] for p in (free_form or {}).get("front", [])]
        shown += [p[w]["power_w"] for p in t.get("paper", []) for w in ("paper", "ours")]
        if shown:  # the fronts and the paper's points, not the far tail of the dense scan, set the scale
            ax.set_ylim(0.9 * min(shown), 2.5 * max(shown))
        ax.set_xscale("symlog", linthresh=10.0, linscale=0.6)
        ax.set_xlim(-1, t.get("window_s", 1000.0) * 1.1)
        ax.set_xlabel("worst T_max over the cell [s]")
        ax.set_ylabel("average power [W]")
        ax.set_title(f"{curve}: energy-outage trade-off (report resolution)", fontsize=10)
        if ax.get_legend_handles_labels()[0]:  # a partial reproduction may have nothing to draw yet
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=1)
    fig.suptitle("Fig. 12 and beyond: the energy-outage trade-off for each family")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _bounds(ax: Any, bounds: dict[str, Any]) -> None:
    """The level-flight floor (no closed flight averages less) and the static covering bound: where N
    disks of the coverage radius cannot cover the cell, T_max = 0 is shaded as certified impossible."""
    floor = bounds.get("floor_w")
    if floor:
        ax.axhline(floor, color="C4", ls="--", lw=1.0, zorder=2, label=f"level-flight floor {floor:.2f} W")
    cover = bounds.get("covering") or {}
    if cover.get("tmax_zero_impossible"):
        ax.axvspan(-1, 0.5, color="C4", alpha=0.25, zorder=1,
                   label=f"T_max = 0 certified impossible ({cover['uavs']} disks of R cannot cover the cell)")
    elif cover:
        ax.plot([], [], " ", label=f"T_max = 0 not excluded ({cover['uavs']} disks of R = "
                                   f"{cover['coverage_radius_ratio']:.3f} rho can cover the cell)")
