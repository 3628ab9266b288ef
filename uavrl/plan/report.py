"""The plan's PLAN.md and heat maps, from :func:`uavrl.plan.assemble.plan_report`'s answers."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from uavrl.plan.assemble import FORMATION

SYMBOL = {"certified_infeasible": "✗ certified", "not_found": "— not found", "missing": "… missing"}


def slack_text(slack_m: float) -> str:
    """A certificate's slack in m, rounded down to the millimetre (never more than certified)."""
    return f"{math.floor(slack_m * 1000.0) / 1000.0:.3f}"


def certificate_slack(cert: dict[str, Any]) -> str:
    """A certificate's slack with its unit: m (disks and bands), or dB of SINR over the threshold
    (shared channels), rounded down to 1e-3 of the unit."""
    if cert.get("slack_m") is None and cert.get("slack_db") is not None:
        return f"{slack_text(cert['slack_db'])} dB"
    return f"{slack_text(cert['slack_m'])} m"


def validated_text(v: dict[str, Any] | None) -> str:
    """What a formation's validation at the report resolution (:class:`uavrl.plan.cell.FormationValidator`)
    reads, as PLAN.md prints it ("" without one)."""
    if not v:
        return ""
    return f"worst T_max {v['tmax_worst_s']:g} s at grid {v['grid_n']}, dt {v['dt_s']:g} s"


def _fmt_req(x: float, unit: str) -> str:
    return f"{x:g} {unit}"


def _k(k: int) -> str:
    return "own" if k == 0 else ("1 (full reuse)" if k == 1 else str(k))


def _cell_text(a: dict[str, Any] | None) -> str:
    if a is None:
        return ""
    if a["status"] == "found":
        mark = "†" if a.get("within_flight_limits") is False else ""
        if a["family"] == FORMATION:
            return f"{a['avg_power_w']:.2f}{mark} (F certified, slack {slack_text(a['certificate']['slack_m'])} m)"
        name, _, assignment = a["family"].partition(" ")
        sure = f" certified, slack {certificate_slack(a['certificate'])}" if a.get("certified") else ""
        return f"{a['avg_power_w']:.2f}{mark} ({name.split('_')[0][0]}{' ' + assignment if assignment else ''}{sure})"
    return SYMBOL[a["status"]]


def _short(w: float) -> str:
    """A power in W in at most four characters (heat-map labels)."""
    return f"{w:.0f}" if w < 1e4 else (f"{w / 1e3:.0f}k" if w < 1e6 else f"{w / 1e6:.0f}M")


def _groups(report: dict[str, Any]) -> list[tuple[float, float]]:
    return list(itertools.product(report["rho"], report["H"]))


def fewest_table(report: dict[str, Any]) -> list[str]:
    caps = report["caps_s"]
    lines = [
        "| requirement | channels | ρ (m) | H (m) | " + " | ".join(f"T_max ≤ {c:g} s" for c in caps) + " |",
        "|---|---|---|---|" + "---|" * len(caps),
    ]
    rows: dict[tuple[Any, ...], dict[float, dict[str, Any]]] = {}
    for f in report["fewest_uavs"]:
        rows.setdefault((f["requirement"], f["channels"], f["rho"], f["H"]), {})[f["cap_s"]] = f
    top = max(report["uavs"])
    for (req, k, rho, h), by_cap in rows.items():
        cells = []
        for c in caps:
            f = by_cap[c]
            text = str(f["fewest"]) if f["fewest"] is not None else f"none ≤ {top}"
            if f.get("within_flight_limits") is False:
                text += "†"
            if f.get("exact"):
                text += " exact"
            if f["certified_infeasible_up_to"] is not None:
                text += f" (N ≤ {f['certified_infeasible_up_to']} certified impossible)"
            if not f["complete"]:
                text += " (cells missing)"
            cells.append(text)
        lines.append(f"| {_fmt_req(req, report['unit'])} | {_k(k)} | {rho:g} | {h:g} | " + " | ".join(cells) + " |")
    return lines


def fewest_designs(report: dict[str, Any]) -> list[str]:
    """PLAN.md's designs of the fewest-UAV answers: each (cell, design) once, with the caps it
    answers, its family, power, worst T_max (a certified formation: its certificate and slack) and
    the ``python -m uavrl.evaluate`` command that evaluates it when pasted back."""
    index = {(c["N"], c["requirement"], c["channels"], c["rho"], c["H"]): c for c in report["cells"]}
    seen: dict[tuple[Any, ...], tuple[dict[str, Any], dict[str, Any], list[float]]] = {}
    for f in report["fewest_uavs"]:
        if f["fewest"] is None:
            continue
        c = index[(f["fewest"], f["requirement"], f["channels"], f["rho"], f["H"])]
        a = c["answers"][repr(float(f["cap_s"]))]
        key = (c["N"], c["requirement"], c["channels"], c["rho"], c["H"], a["command"])
        seen.setdefault(key, (c, a, []))[2].append(f["cap_s"])
    if not seen:
        return []
    lines = [
        "### The fewest-UAV answers' designs",
        "",
        "Each pasted into a shell evaluates that design in its cell (at the plan's report resolution; "
        "a formation's certificate is grid-free).",
        "",
    ]
    for c, a, caps in seen.values():
        where = (
            f"{_fmt_req(c['requirement'], report['unit'])}, channels {_k(c['channels'])}, ρ = {c['rho']:g} m, "
            f"H = {c['H']:g} m, N = {c['N']}, T_max ≤ {', '.join(f'{x:g}' for x in caps)} s"
        )
        mark = "" if a.get("within_flight_limits") is not False else ", outside the flight limits"
        if a["family"] == FORMATION:
            what = (
                f"certified formation ({a['certificate']['kind']}, slack {slack_text(a['certificate']['slack_m'])} m, "
                f"worst T_max = 0 over the continuum cell; validated: {validated_text(a['validated'])}), "
                f"{a['avg_power_w']:.2f} W, τ = {a['design']['tau_s']:.1f} s"
            )
        elif a.get("certified"):
            what = (
                f"{a['family']} (a search result, certified: {a['certificate']['kind']}, slack "
                f"{certificate_slack(a['certificate'])}, worst T_max = 0 over the continuum cell), "
                f"{a['avg_power_w']:.2f} W, worst T_max {a['tmax_worst_s']:g} s at the report resolution"
            )
        else:
            what = (
                f"{a['family']} (a search result), {a['avg_power_w']:.2f} W, worst T_max {a['tmax_worst_s']:g} s at "
                "the report resolution"
            )
        lines += [f"- {where}: {what}{mark}", "", "  ```", f"  {a['command']}", "  ```", ""]
    return lines


def formation_rows(
    s: Any, scenario: Any, flight: Any, extra: tuple[str, ...] = (), validator: Any = None
) -> list[dict[str, Any]]:
    """The fewest UAVs for full coverage on own channels by formations, for every SNR requirement,
    rho and H of the plan (:func:`uavrl.physics.formations.fewest_uavs`: the proven lower bound, the
    fewest certified formation up to 30 UAVs, its least power within ``flight``'s limits), from the
    plan's ``scenario`` constants, each formation validated at the report resolution by
    ``validator`` (:class:`uavrl.plan.cell.FormationValidator`; None: one of the plan's config
    without overrides) from its command with ``extra`` (:func:`uavrl.plan.assemble.cell_physics`'s);
    [] for rate requirements or without own channels in the plan."""
    import dataclasses

    from uavrl.physics.formations import fewest_uavs, formation_command
    from uavrl.plan.cell import FormationValidator

    validator = FormationValidator() if validator is None else validator

    if s.requirement != "snr" or 0 not in s.channels:
        return []
    rows = []
    for req, rho, h in itertools.product(s.requirements, s.rho, s.H):
        sc = dataclasses.replace(
            scenario,
            gamma_db=float(req),
            rho=float(rho),
            H=float(h),
            channels=None,
            threshold="snr",
            assignment="static",
        )
        a = fewest_uavs(sc, 30, flight.v_min, flight.v_max, flight.load_max)
        f = a.formation
        label = f"formations for {req:g} dB, rho={rho:g} m, H={h:g} m (N = {a.found})"
        checked = None if f is None else validator(formation_command(f, sc, extra), a.found, f.power_w, label)
        rows.append(
            {
                "requirement": float(req),
                "rho": float(rho),
                "H": float(h),
                "coverage_radius_m": sc.coverage_radius,
                "lower": a.lower,
                "found": a.found,
                "exact": a.exact,
                "n_max": a.n_max,
                "kind": None if f is None else f.kind,
                "slack_m": None if f is None else f.slack_m,
                "avg_power_w": None if f is None else f.power_w,
                "tau_s": None if f is None else f.tau_s,
                "within_flight_limits": None if f is None else f.within,
                "validated": checked,
            }
        )
    return rows


def formation_table(report: dict[str, Any]) -> list[str]:
    """PLAN.md's rows of :func:`formation_rows` (nothing where there are none)."""
    rows = report.get("formations") or []
    if not rows:
        return []
    lines = [
        "## Full coverage by formations (certified without a grid)",
        "",
        "Every UAV circles the cell's centre; the cover is certified over the continuum cell "
        "(`uavrl/physics/certificate.py`), own channels, T_max = 0. *lower*: fewer UAVs are certified "
        "unable (proven covering radii for N ≤ 7, the area bound beyond); *found*: the fewest shipped "
        "cover that certifies (a search result, up to 30 UAVs); exact where they meet; *validated*: the "
        "formation's design evaluated at the report resolution, as every answer is.",
        "",
        "| requirement | ρ (m) | H (m) | lower | found | exact | least power (W) | τ (s) | formation | validated |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        found = f"none ≤ {r['n_max']}" if r["found"] is None else str(r["found"])
        power = (
            "" if r["avg_power_w"] is None else f"{r['avg_power_w']:.2f}" + ("" if r["within_flight_limits"] else "†")
        )
        tau = "" if r["tau_s"] is None else f"{r['tau_s']:.1f}"
        lines.append(
            f"| {_fmt_req(r['requirement'], report['unit'])} | {r['rho']:g} | {r['H']:g} | "
            f"{'—' if r['lower'] is None else r['lower']} | {found} | {'yes' if r['exact'] else 'no'} | "
            f"{power} | {tau} | {r['kind'] or ''} | {validated_text(r.get('validated'))} |"
        )
    return lines + [""]


def power_tables(report: dict[str, Any]) -> list[str]:
    out: list[str] = []
    uavs = report["uavs"]
    index = {(c["N"], c["requirement"], c["channels"], c["rho"], c["H"]): c for c in report["cells"]}
    for rho, h in _groups(report):
        for cap in report["caps_s"]:
            out += [
                "",
                f"### T_max ≤ {cap:g} s (ρ = {rho:g} m, H = {h:g} m): least average power in W (family)",
                "",
                "| requirement | channels | " + " | ".join(f"N = {n}" for n in uavs) + " |",
                "|---|---|" + "---|" * len(uavs),
            ]
            for req, k in itertools.product(report["requirements"], report["channels"]):
                row = [index.get((n, req, k, rho, h)) for n in uavs]
                texts = [
                    _cell_text(None if c is None else c["answers"][repr(float(cap))]) or "n/a (K > N)" for c in row
                ]
                out.append(f"| {_fmt_req(req, report['unit'])} | {_k(k)} | " + " | ".join(texts) + " |")
    return out


def markdown(report: dict[str, Any], figures: list[str], about: list[str]) -> str:
    lines = [
        f"# Fleet plan `{report['name']}`",
        "",
        *about,
        "",
        "Each answer is the least average power over every family whose worst T_max over the cell, "
        "validated at the report resolution, meets the cap, a design within the fixed-wing flight limits "
        "first (one outside them answers only where none within meets the cap). *✗ certified*: N disks of the coverage radius "
        "cannot cover the cell, so no design of any family reaches T_max = 0 (a fact, not a search "
        "result). *— not found*: no validated design met the cap (the bound does not exclude one). "
        "*†*: the design leaves the fixed-wing flight limits (`flight.*`; `flight.enforce=true` makes them "
        "binding). "
        "Family letters: "
        + ", ".join(
            [f"{f.split('_')[0][0]} = {f}" for f in report["families"]]
            + ["F = the cell's certified formation"] * _any_formation(report)
        )
        + ".",
        *([formation_legend(report), ""] if _any_formation(report) else [""]),
        "## The fewest UAVs",
        "",
        *fewest_table(report),
        "",
        *fewest_designs(report),
        *formation_table(report),
        "## Least average power",
        *power_tables(report),
        "",
    ]
    if figures:
        lines += ["## Heat maps", ""] + [f"![{f}]({f})" for f in figures] + [""]
    if report["missing_cells"]:
        lines += [f"**{report['missing_cells']} cell run(s) missing**: run the same command again to compute them.", ""]
    return "\n".join(lines)


def formation_legend(report: dict[str, Any]) -> str:
    """PLAN.md's legend of the certified formations among the answers, with what their validation at
    the report resolution read in this run (:class:`uavrl.plan.cell.FormationValidator`)."""
    checks = [c["formation"]["validated"] for c in report["cells"] if c.get("formation") is not None]
    at = " and ".join(f"grid {g}, dt {d:g} s" for g, d in sorted({(v["grid_n"], v["dt_s"]) for v in checks}))
    return (
        "*F certified, slack s m*: on own channels with an SNR requirement, the shipped cover of the cell's N UAVs "
        "flown as a formation circling the centre, whose worst T_max over the continuum cell is certified 0 "
        "(`uavrl/physics/certificate.py`, no grid), s its certificate's slack (R less the least radius that still "
        "covers, rounded down to the mm); it meets every cap and answers where it costs no more than the families' "
        "best. Each is validated like every answer: its printed design, evaluated at the report resolution "
        f"({at}), reads worst T_max {max(v['tmax_worst_s'] for v in checks):g} s, least P_c "
        f"{min(v['pc_min'] for v in checks):g} and its closed-form power. "
        "*r certified, slack s m* (or *s dB*): a rings design (two concentric rings at their own speeds, a search "
        "result) whose radial bands cover the whole cell at every instant (on shared channels: a rigid rotation whose "
        "SINR bound clears the threshold everywhere, its slack in dB), so its worst T_max = 0 holds off the grid too. "
        "*exact* (T_max = 0): the fewest found equals the proven lower bound and that fleet's cover is "
        "certified. Every other number is a search result over the families."
    )


def _any_formation(report: dict[str, Any]) -> bool:
    return any(c.get("formation") is not None for c in report["cells"])


def plot_heatmaps(out: Path, report: dict[str, Any]) -> list[str]:
    """One figure per (rho, H): panels of (channels K) x (cap) (beyond 12 fleets one column, a panel
    per (cap, K)), each a map of the least power over
    (N, requirement), every found power printed in its cell; certified-infeasible cells hatched,
    not-found cells grey with a dash. The colours span the powers' robust limits
    (:func:`uavrl.reporting.plots.log_norm`; beyond them, the end colours and the bar's arrows)."""
    from matplotlib.patches import Rectangle

    from uavrl.reporting.plots import log_colour_bar, log_norm, plt, save_figure

    names = []
    uavs, reqs, caps, ks = report["uavs"], report["requirements"], report["caps_s"], report["channels"]
    index = {(c["N"], c["requirement"], c["channels"], c["rho"], c["H"]): c for c in report["cells"]}
    powers = [a["avg_power_w"] for c in report["cells"] for a in c["answers"].values() if a["status"] == "found"]
    norm, extend = log_norm(powers)  # robust limits: a few huge answers do not squash the rest into one colour
    cmap = plt.get_cmap("viridis")
    for rho, h in _groups(report):
        wide = max(2.6, 0.42 * len(uavs))  # a panel's width (in): every power label readable up to N = 30
        fig, axes = (
            plt.subplots(
                len(caps) * len(ks),
                1,
                figsize=(wide + 1.2, 0.3 * len(reqs) * len(caps) * len(ks) + 1.4),
                squeeze=False,
                constrained_layout=True,
            )
            if len(uavs) > 12
            else plt.subplots(
                len(ks),
                len(caps),
                figsize=(2.6 * len(caps) + 1.2, 2.4 * len(ks) + 0.8),
                squeeze=False,
                constrained_layout=True,
            )
        )
        for (i, k), (j, cap) in itertools.product(enumerate(ks), enumerate(caps)):
            ax = axes[j * len(ks) + i, 0] if len(uavs) > 12 else axes[i, j]  # many fleets: one panel per row
            for (x, n), (y, req) in itertools.product(enumerate(uavs), enumerate(reqs)):
                c = index.get((n, req, k, rho, h))
                if c is None:
                    continue
                a = c["answers"][repr(float(cap))]
                face = cmap(norm(a["avg_power_w"])) if a["status"] == "found" else "0.85"
                ax.add_patch(
                    Rectangle(
                        (x - 0.5, y - 0.5),
                        1,
                        1,
                        facecolor=face,
                        edgecolor="white",
                        hatch="xxx" if a["status"] == "certified_infeasible" else None,
                    )
                )
                if a["status"] == "found":
                    dagger = "†" if a.get("within_flight_limits") is False else ""
                    ax.text(
                        x,
                        y,
                        _short(a["avg_power_w"]) + dagger,
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="white" if norm(a["avg_power_w"]) < 0.6 else "black",
                    )
                elif a["status"] == "not_found":
                    ax.text(x, y, "–", ha="center", va="center", fontsize=8)
            ax.set_xlim(-0.5, len(uavs) - 0.5)
            ax.set_ylim(-0.5, len(reqs) - 0.5)
            ax.set_xticks(range(len(uavs)), [str(n) for n in uavs], fontsize=7)
            ax.set_yticks(range(len(reqs)), [f"{r:g}" for r in reqs], fontsize=7)
            ax.set_title(f"T_max ≤ {cap:g} s, channels {_k(k)}", fontsize=8)
            if ax is axes[-1, 0] or len(uavs) <= 12 and i == len(ks) - 1:
                ax.set_xlabel("N (UAVs)", fontsize=8)
            if ax is axes[0, 0] or len(uavs) > 12 or j == 0:
                ax.set_ylabel(f"requirement ({report['unit']})", fontsize=8)
        log_colour_bar(fig, axes, cmap, norm, extend, "least average power [W]")
        moving = ", channels given out by proximity" if report.get("assignments") == "proximity" else ""
        fig.suptitle(
            f"least average power, ρ = {rho:g} m, H = {h:g} m{moving}\n"
            "hatched: certified infeasible · grey –: not found · †: outside the flight limits",
            fontsize=9,
        )
        name = f"plan_rho{rho:g}_H{h:g}.png"
        save_figure(fig, out / name)
        plt.close(fig)
        names.append(name)
    return names


def gaps(report: dict[str, Any]) -> np.ndarray:
    """Every found answer's gap to the level-flight floor in % (for the summary line)."""
    return np.array(
        [a["gap_to_floor_pct"] for c in report["cells"] for a in c["answers"].values() if a["status"] == "found"]
    )
