"""From the cells' ``cell.json`` to the plan's answers: the least power at each T_max cap, the fewest
UAVs, and what is certified.

For a cell (one scenario) and a cap T on the worst T_max over the cell, the answer is the design of
least average power, over every family, whose worst T_max *at the report resolution* is <= T
(:func:`answer`). Its status is one of

* ``found``: that design, its family, power (W), worst T_max (s) and gap to the level-flight floor;
* ``certified_infeasible``: T = 0 and N disks of the coverage radius cannot cover the cell
  (:func:`uavrl.physics.bounds.covering_bound`): no design of any family reaches it, whatever a
  finite grid reads (the reading is kept as ``grid_reads_zero``);
* ``not_found``: no validated design meets T, the bound does not exclude it (a search result, not a
  fact), with the least worst T_max that was validated;
* ``missing``: a family's cell has not run (an interrupted plan): no answer yet.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

from uavrl.errors import ConfigError
from uavrl.physics.interference import partitions
from uavrl.plan.settings import PROXIMITY, CellSettings, PlanSettings
from uavrl.runs import RunFolder

CELLS = "cells"
SEP = " "
"""Between a family and a channel assignment in an answer's ``family`` (``oval_tau 00111``)."""
TIME_SLACK_S = 1e-9
"""Worst T_max is a multiple of the coverage step; a cap is met when T_max <= cap + this (s)."""


def family_label(family: str, s: PlanSettings) -> str:
    """The folder of a family's cells: its name, ``_tau`` when tau is searched too."""
    return f"{family}_tau" if s.search_tau else family


def expected_cells(s: PlanSettings) -> list[CellSettings]:
    """Every cell of the plan's grid, in order (N, requirement, K, rho, H); K > N is no cell."""
    out = []
    for n, req, k, rho, h in itertools.product(s.uavs, s.requirements, s.channels, s.rho, s.H):
        if k <= n:
            out.append(CellSettings(N=n, mode=s.requirement, requirement=float(req), channels=k, rho=float(rho),
                                    H=float(h)))
    return out


def assignments_of(cell: CellSettings, s: PlanSettings) -> list[str]:
    """The channel assignments a cell is solved for: round robin (''), or with ``plan.assignments=all``
    every partition of its N UAVs into K >= 1 channels, or with ``plan.assignments=proximity`` the
    channels given out by proximity (K >= 1)."""
    if s.assignments == "all" and cell.channels >= 1:
        return partitions(cell.N, cell.channels)
    if s.assignments == PROXIMITY and cell.channels >= 1:
        return [PROXIMITY]
    return [""]


def cell_key(cell: dict[str, Any]) -> tuple[Any, ...]:
    """A cell (as cell.json's ``cell``, or a CellSettings' fields) as a hashable key."""
    return (int(cell["N"]), str(cell["mode"]), float(cell["requirement"]), int(cell["channels"]),
            float(cell["rho"]), float(cell["H"]), str(cell.get("assignment", "")))


def key_of(cell: CellSettings, assignment: str = "") -> tuple[Any, ...]:
    return cell_key({"N": cell.N, "mode": cell.mode, "requirement": cell.requirement, "channels": cell.channels,
                     "rho": cell.rho, "H": cell.H, "assignment": assignment})


def cell_fault(obj: Any) -> str | None:
    """Why a cell.json cannot be reported (None when it can): missing fields, a power below the
    level-flight floor or not finite, a worst T_max outside [0, window]."""
    try:
        floor, window = float(obj["floor_w"]), float(obj["window_s"])
        cell_key(obj["cell"])
        obj["covering"]["tmax_zero_impossible"]
        obj["scenario"]["channels"]
        rows = obj["validated"]
        for r in rows:
            t, p = r["tmax_worst_s"], r["avg_power_w"]
            if p is not None and not (math.isfinite(p) and p >= floor * (1 - 1e-9)):
                return f"holds an average power of {p!r} W below the level-flight floor {floor:.2f} W"
            if t is not None and not (0.0 <= t <= window + TIME_SLACK_S):
                return f"holds a worst T_max of {t!r} s outside [0, {window:g}] s"
    except (KeyError, TypeError, ValueError) as e:
        return f"lacks or garbles {e}"
    return None


def load_cells(out: Path) -> dict[tuple[str, tuple[Any, ...]], dict[str, Any]]:
    """Every finished cell under ``out/cells``: (family folder, cell key) -> its cell.json. A file
    that cannot be read or reported is refused with one line naming it."""
    found: dict[tuple[str, tuple[Any, ...]], dict[str, Any]] = {}
    root = out / CELLS
    if not root.is_dir():
        return found
    for f in sorted(root.glob("*/*/cell.json")):
        if any(p.is_symlink() for p in (f.parent.parent, f.parent, f)) or not f.is_file():
            raise ConfigError(f"{f}: not a plain file in a cell's folder: remove that cell's folder (a re-run computes "
                              "it again)")
        try:
            obj = json.loads(RunFolder(f.parent).read_text(f.name))  # (never through a link)
            why = cell_fault(obj)
        except (OSError, ValueError) as e:
            why = f"is not readable JSON ({e})"
        if why:
            raise ConfigError(f"cell folder {f.parent}: cell.json {why}: remove that folder (a re-run of the plan "
                              "computes it again)")
        found[(f.parent.parent.name, cell_key(obj["cell"]))] = obj
    return found


def answer(cells: dict[str, dict[str, Any] | None], cap: float) -> dict[str, Any]:
    """The least-power design of every family's cell (family -> cell.json, None when it has not run)
    whose validated worst T_max is <= ``cap`` s; see the module's statuses."""
    done = {f: c for f, c in cells.items() if c is not None}
    if cap == 0.0 and any(c["covering"]["tmax_zero_impossible"] for c in done.values()):
        reads = [f for f, c in done.items() for r in c["validated"] if r["tmax_worst_s"] == 0.0]
        first = next(iter(done.values()))
        return {"status": "certified_infeasible", "statement": first["covering"]["statement"],
                "grid_reads_zero": sorted(set(reads))}
    if len(done) < len(cells):
        return {"status": "missing", "families": sorted(f for f, c in cells.items() if c is None)}
    best: dict[str, Any] | None = None
    least: tuple[float, str] | None = None
    for family, c in done.items():
        for r in c["validated"]:
            t, p = r["tmax_worst_s"], r["avg_power_w"]
            if t is None or p is None:
                continue
            if least is None or t < least[0]:
                least = (t, family)
            if t <= cap + TIME_SLACK_S and (best is None or p < best["avg_power_w"]):
                floor = c["floor_w"]
                best = {"status": "found", "family": family, "design": r["design"], "avg_power_w": p,
                        "tmax_worst_s": t, "gap_to_floor_w": p - floor, "gap_to_floor_pct": 100.0 * (p - floor) / floor,
                        "within_flight_limits": (r.get("flight") or {}).get("within_limits"),
                        "channel_labels": c["scenario"]["channels"]}
    if best is not None:
        return best
    return {"status": "not_found", "least_tmax_s": None if least is None else least[0],
            "least_tmax_family": None if least is None else least[1]}


def fewest_uavs(rows: list[dict[str, Any]], uavs: tuple[int, ...]) -> dict[str, Any]:
    """For one (requirement, K, rho, H, cap): the fewest N of ``uavs`` with a found design, and the
    largest N up to which every fleet of the plan is certified infeasible (None: none is)."""
    by_n = {r["N"]: r["answer"]["status"] for r in rows}
    found = [n for n in uavs if by_n.get(n) == "found"]
    certified = None
    for n in uavs:
        if by_n.get(n) != "certified_infeasible":
            break
        certified = n
    return {"fewest": found[0] if found else None, "certified_infeasible_up_to": certified,
            "complete": all(by_n.get(n) not in (None, "missing") for n in uavs if not found or n <= found[0])}


def plan_report(s: PlanSettings, found: dict[tuple[str, tuple[Any, ...]], dict[str, Any]]) -> dict[str, Any]:
    """The plan's answers (what plan.json holds) from the finished cells ``found``."""
    families = [family_label(f, s) for f in s.families]
    cells_out = []
    for cell in expected_cells(s):
        per = {f"{f}{SEP}{a}" if a else f: found.get((f, key_of(cell, a)))
               for f in families for a in assignments_of(cell, s)}
        any_cell = next((c for c in per.values() if c is not None), None)
        entry = {"N": cell.N, "requirement": cell.requirement, "channels": cell.channels, "rho": cell.rho, "H": cell.H,
                 "scenario": None if any_cell is None else any_cell["scenario"],
                 "covering": None if any_cell is None else any_cell["covering"]["static_cover"],
                 "floor_w": None if any_cell is None else any_cell["floor_w"],
                 "fronts": {f: None if c is None else len(c["validated"]) for f, c in per.items()},
                 "answers": {repr(float(cap)): answer(per, float(cap)) for cap in s.caps}}
        cells_out.append(entry)
    fewest = []
    for req, k, rho, h in itertools.product(s.requirements, s.channels, s.rho, s.H):
        group = [c for c in cells_out if (c["requirement"], c["channels"], c["rho"], c["H"]) == (req, k, rho, h)]
        for cap in s.caps:
            rows = [{"N": c["N"], "answer": c["answers"][repr(float(cap))]} for c in group]
            fewest.append({"requirement": req, "channels": k, "rho": rho, "H": h, "cap_s": float(cap),
                           **fewest_uavs(rows, tuple(n for n in s.uavs if n >= k))})
    missing = sorted({f"{f}/{c['N']}/{c['requirement']}/{c['channels']}/{c['rho']}/{c['H']}"
                      for c in cells_out for f, n in c["fronts"].items() if n is None})
    return {"name": s.name, "requirement": s.requirement, "unit": "dB" if s.requirement == "snr" else "bit/s/Hz",
            "uavs": list(s.uavs), "requirements": list(s.requirements), "channels": list(s.channels),
            "rho": list(s.rho), "H": list(s.H), "caps_s": [float(c) for c in s.caps], "families": families,
            "assignments": s.assignments,
            "cells": cells_out, "fewest_uavs": fewest, "missing_cells": len(missing)}
