"""The convention audit: every design the paper reports, under every reading of every open convention.

For each row of ``uavrl/data/paper_tables.csv`` the design is evaluated

* for the average power under each energy method of its family (spiral ``cycle`` / ``leg``, oval
  ``exact`` / ``eq16``; ovals also under each ``traverse``, which changes the m A.V term) at each
  power step ``energy_dts``;
* for the worst T_max under each trajectory convention of its family (spiral ``wrap``, oval
  ``schedule`` x ``traverse``) and each coverage ``window``, at the report resolution (``coverage.*``).

A reading *reproduces* a number when it is within :data:`POWER_TOL` (relative) of the paper's power
or within :data:`TMAX_TOL_S` of its T_max. :func:`findings` lists the paper's inconsistencies the
numbers reveal, each with the numbers that show it. Nothing here is tuned to match.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

from uavrl.core.lazy import lazy_import
from uavrl.reporting.paper_tables import PaperRow, paper_rows
from uavrl.physics import CURVES, CoverageSpec, EnergySpec, Scenario, coverage, make_curve

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)

POWER_TOL = 0.01
"""A power reading reproduces the paper's within 1 % (the tables give 3-5 significant digits)."""
TMAX_TOL_S = 1.0
"""A T_max reading reproduces the paper's within 1 s (the paper gives no grid or time step)."""


def trajectory_readings(curve: str) -> list[dict[str, str]]:
    """Every combination of the family's convention options."""
    cls = CURVES[curve]
    keys = list(cls.options)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(cls.options[k] for k in keys))]


def audit_row(
    row: PaperRow, scenario: Scenario, spec: CoverageSpec, energy_dts: list[float], windows: list[str]
) -> dict[str, Any]:
    """All readings of one paper row, the default one, and the closest ones."""
    cls = CURVES[row.curve]
    params = torch.tensor([[row.design[p] for p in cls.param_names]], dtype=torch.float64)  # tau: the tables' column
    default_curve = make_curve(row.curve, scenario)
    powers = []
    power_options = (
        [o for o in trajectory_readings(row.curve) if "traverse" in o and o.get("schedule") == "delay"]
        if "traverse" in cls.options
        else [{}]
    )
    for method in cls.energy_methods:
        for opts in power_options:
            c = make_curve(row.curve, scenario, **opts)
            for dt in energy_dts:
                if dt > float(c.energy_span(method, params).min()):
                    continue
                p = float(c.average_power(params, method, dt)[0])
                powers.append(
                    {
                        "method": method,
                        "energy_dt_s": dt,
                        **({"traverse": opts["traverse"]} if opts else {}),
                        "avg_power_w": p,
                        "diff_w": p - row.power_w,
                        "reproduces": abs(p - row.power_w) <= POWER_TOL * row.power_w,
                    }
                )
    tmaxes = []
    for opts in trajectory_readings(row.curve):
        c = make_curve(row.curve, scenario, **opts)
        for window in windows:
            res = coverage(c, params, replace(spec, window=window))
            t = float(res.tmax_worst[0])
            tmaxes.append(
                {
                    **opts,
                    "window": window,
                    "tmax_worst_s": t,
                    "coverage_min": float(res.coverage_min[0]),
                    "diff_s": t - row.tmax_s,
                    "reproduces": abs(t - row.tmax_s) <= TMAX_TOL_S,
                }
            )
    default_method = default_curve.energy_methods[0]
    default_opts = {k: v[0] for k, v in cls.options.items()}
    # the default reading (the project's defaults: the first method at energy.dt's default step, the
    # horizon window), computed here when energy_dts or windows leave it out
    default_dt = EnergySpec().dt
    power = next(
        (
            r["avg_power_w"]
            for r in powers
            if r["method"] == default_method
            and r["energy_dt_s"] == default_dt
            and r.get("traverse", default_opts.get("traverse")) == default_opts.get("traverse")
        ),
        None,
    )
    tmax = next(
        (
            r["tmax_worst_s"]
            for r in tmaxes
            if r["window"] == "horizon" and all(r[k] == v for k, v in default_opts.items())
        ),
        None,
    )
    default = {
        "avg_power_w": float(default_curve.average_power(params, default_method, default_dt)[0])
        if power is None
        else power,
        "tmax_worst_s": float(coverage(default_curve, params, replace(spec, window="horizon")).tmax_worst[0])
        if tmax is None
        else tmax,
    }
    return {
        "id": row.id,
        "table": row.table,
        "label": row.label,
        "problem": row.problem,
        "curve": row.curve,
        "design": row.design,
        "paper": {"avg_power_w": row.power_w, "tmax_worst_s": row.tmax_s},
        "default": default,
        "powers": powers,
        "tmaxes": tmaxes,
        "closest_power": min(powers, key=lambda r: abs(r["diff_w"])),
        "closest_tmax": min(tmaxes, key=lambda r: abs(r["diff_s"])),
        "power_reproduced": any(r["reproduces"] for r in powers),
        "tmax_reproduced": any(r["reproduces"] for r in tmaxes),
    }


def audit(scenario: Scenario, spec: CoverageSpec, energy_dts: list[float], windows: list[str]) -> list[dict[str, Any]]:
    """:func:`audit_row` for every row of the paper's tables."""
    return [audit_row(r, scenario, spec, energy_dts, windows) for r in paper_rows()]


def findings(rows: list[dict[str, Any]], scenario: Scenario) -> list[dict[str, Any]]:
    """The paper's inconsistencies the audited numbers reveal, each with the numbers behind it."""
    out = []
    floor = scenario.level_flight_min_power
    by_id = {r["id"]: r for r in rows}
    for r in rows:
        paper = r["paper"]
        if paper["avg_power_w"] < floor:
            legs = [p for p in r["powers"] if p["avg_power_w"] < floor]
            out.append(
                {
                    "id": r["id"],
                    "what": f"{r['label']}: {paper['avg_power_w']:g} W is below {floor:.2f} W, the least "
                    "any closed flight can average (min over v of c1 v^3 + c2/v); only the open-leg reading "
                    "(energy.method=leg, which keeps m A.V over one leg) goes below it, e.g. "
                    + ", ".join(f"{p['avg_power_w']:.1f} W at energy.dt={p['energy_dt_s']:g} s" for p in legs[:3]),
                }
            )
        if not r["power_reproduced"]:
            lo = min(p["avg_power_w"] for p in r["powers"])
            hi = max(p["avg_power_w"] for p in r["powers"])
            c = r["closest_power"]
            out.append(
                {
                    "id": r["id"],
                    "what": f"{r['label']}: no energy reading gives {paper['avg_power_w']:g} W within "
                    f"{POWER_TOL:.0%}; the readings span {lo:.1f}-{hi:.1f} W, the closest is {c['method']} at "
                    f"energy.dt={c['energy_dt_s']:g} s: {c['avg_power_w']:.1f} W",
                }
            )
        if not r["tmax_reproduced"]:
            c = r["closest_tmax"]
            opts = ", ".join(f"{k}={v}" for k, v in c.items() if k in ("wrap", "schedule", "traverse", "window"))
            lo = min(t["tmax_worst_s"] for t in r["tmaxes"])
            out.append(
                {
                    "id": r["id"],
                    "what": f"{r['label']}: no trajectory convention gives a worst T_max of "
                    f"{paper['tmax_worst_s']:g} s (within {TMAX_TOL_S:g} s); the least over all readings is "
                    f"{lo:g} s, the closest reading ({opts}) gives {c['tmax_worst_s']:g} s",
                }
            )
    for row in paper_rows():
        if row.text_tmax_s is not None and row.text_tmax_s != row.tmax_s:
            out.append(
                {
                    "id": row.id,
                    "what": f"{row.label}: the table gives T_max = {row.tmax_s:g} s, the text "
                    f'"the maximum value for T_max is {row.text_tmax_s:g}s" for the same design',
                }
            )
    p3a, p4 = by_id.get("table4a"), by_id.get("table5")
    if p3a and p4:
        least = min(t["tmax_worst_s"] for t in p3a["tmaxes"])
        out.append(
            {
                "id": "table5",
                "what": f"Table 5 claims T_max = 1 s for P4, but the P3.a design that minimises "
                f"T_max (Table 4a) reaches {least:g} s at best under our readings, so T_th = 1 s is infeasible "
                "for spirals here (see the ground truth of P4)",
            }
        )
    return out


def markdown(rows: list[dict[str, Any]], found: list[dict[str, Any]], spec: CoverageSpec) -> str:
    """The audit as Markdown: one summary table, then the findings."""
    lines = [
        f"Coverage at grid {spec.grid_n}, dt {spec.dt:g} s; power readings at the listed energy.dt.",
        "",
        "| table | design | paper P (W) | ours P, default (W) | closest P reading | paper T_max (s) | "
        "ours T_max, default (s) | closest T_max reading | reproduced |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        design = ", ".join(f"{k}={v:g}" for k, v in r["design"].items())
        cp, ct = r["closest_power"], r["closest_tmax"]
        cp_text = f"{cp['method']}{'/' + cp['traverse'] if 'traverse' in cp else ''} dt={cp['energy_dt_s']:g}: {cp['avg_power_w']:.1f}"
        ct_text = (
            "/".join(str(ct[k]) for k in ct if k in ("wrap", "schedule", "traverse", "window"))
            + f": {ct['tmax_worst_s']:g}"
        )
        rep = (
            ", ".join(n for n, ok in (("power", r["power_reproduced"]), ("T_max", r["tmax_reproduced"])) if ok)
            or "neither"
        )
        lines.append(
            f"| {r['table']} | {design} | {r['paper']['avg_power_w']:g} | {r['default']['avg_power_w']:.1f} | "
            f"{cp_text} | {r['paper']['tmax_worst_s']:g} | {r['default']['tmax_worst_s']:g} | {ct_text} | {rep} |"
        )
    lines += ["", "Inconsistencies the numbers reveal:", ""] + [f"- {f['what']}" for f in found]
    return "\n".join(lines) + "\n"
