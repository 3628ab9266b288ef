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

On own channels with an SNR requirement every cell also has a candidate that needs no grid: the
shipped cover of its N UAVs flown as a formation (:func:`uavrl.physics.formations.formation_of`),
whose worst T_max over the continuum cell is certified 0 (:mod:`uavrl.physics.certificate`), so it
meets every cap (its printed design validated at the report resolution too, like every answer:
:class:`uavrl.plan.cell.FormationValidator`); it answers (family :data:`FORMATION`, ``certified``, the certificate's slack in m)
wherever it costs no more than the families' best. Cells above ``plan.families_up_to`` are
answered by it and the rings (a construction of about a thousand designs, computed for every N).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from collections.abc import Callable
from typing import Any

from uavrl.core.errors import ConfigError
from uavrl.physics.evaluator import FLOOR_RTOL
from uavrl.physics.interference import partitions
from uavrl.plan.settings import PROXIMITY, RINGS, RINGS_FROM, CellSettings, PlanSettings
from uavrl.shell.runs import RunFolder

CELLS = "cells"
SEP = " "
"""Between a family and a channel assignment in an answer's ``family`` (``oval_tau 00111``)."""
FORMATION = "certified_formation"
"""The ``family`` of an answer that is a certified formation (PLAN.md's letter F)."""
TIME_SLACK_S = 1e-9
"""Worst T_max is a multiple of the coverage step; a cap is met when T_max <= cap + this (s)."""


def family_label(family: str, s: PlanSettings) -> str:
    """The folder of a family's cells: its name, ``_tau`` when tau is searched too (the rings'
    construction sets its periods itself: ``rings``)."""
    return f"{family}_tau" if s.search_tau and family != RINGS else family


def families_of(cell: CellSettings, s: PlanSettings) -> tuple[str, ...]:
    """The families whose fronts a cell is solved with: every one of the plan's (the rings from
    :data:`~uavrl.plan.settings.RINGS_FROM` UAVs on); above ``plan.families_up_to`` only the rings,
    a construction of about a thousand designs (those cells are answered by them and the
    certified formations)."""
    above = s.families_up_to is not None and cell.N > s.families_up_to
    return tuple(f for f in s.families if (f != RINGS and not above) or (f == RINGS and cell.N >= RINGS_FROM))


def expected_cells(s: PlanSettings) -> list[CellSettings]:
    """Every cell of the plan's grid, in order (N, requirement, K, rho, H); K > N is no cell."""
    out = []
    for n, req, k, rho, h in itertools.product(s.uavs, s.requirements, s.channels, s.rho, s.H):
        if k <= n:
            out.append(
                CellSettings(N=n, mode=s.requirement, requirement=float(req), channels=k, rho=float(rho), H=float(h))
            )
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
    return (
        int(cell["N"]),
        str(cell["mode"]),
        float(cell["requirement"]),
        int(cell["channels"]),
        float(cell["rho"]),
        float(cell["H"]),
        str(cell.get("assignment", "")),
    )


def key_of(cell: CellSettings, assignment: str = "") -> tuple[Any, ...]:
    return cell_key(
        {
            "N": cell.N,
            "mode": cell.mode,
            "requirement": cell.requirement,
            "channels": cell.channels,
            "rho": cell.rho,
            "H": cell.H,
            "assignment": assignment,
        }
    )


def cell_fault(obj: Any, facts: Any = None) -> str | None:
    """Why a cell.json cannot be reported (None when it can): missing fields, a power below the
    level-flight floor or not finite, a worst T_max outside [0, window]. With ``facts`` (a
    :class:`uavrl.plan.cell.CellFacts`, computed from the plan's config for the cell's scenario and
    family), the floor, the window and the covering bound are the scenario's own, the cell's must
    agree with them, and every design must be one of the family's (its parameters, in their
    allowed ranges); without, they are the cell's own statements (a cell of no family the plan
    reports)."""
    try:
        floor, window = float(obj["floor_w"]), float(obj["window_s"])
        cell_key(obj["cell"])
        impossible = obj["covering"]["tmax_zero_impossible"]
        obj["scenario"]["channels"]
        rows = obj["validated"]
        if facts is not None and (why := _against(facts, floor, window, impossible)):
            return why
        if facts is not None:
            floor, window = facts.floor_w, facts.window_s
        for r in rows:
            t, p = r["tmax_worst_s"], r["avg_power_w"]
            if p is not None and not (math.isfinite(p) and p >= floor * (1 - FLOOR_RTOL)):
                return f"holds an average power of {p!r} W below the level-flight floor {floor:.2f} W"
            if t is not None and not (0.0 <= t <= window * (1 + FLOOR_RTOL)):
                return f"holds a worst T_max of {t!r} s outside [0, {window:g}] s"
            if facts is not None and (why := _design_fault(facts.curve, r["design"])):
                return why
            if facts is not None and (why := _certificate_fault(facts.curve, r)):
                return why
    except (KeyError, TypeError, ValueError) as e:
        return f"lacks or garbles {e}"
    return None


def _against(facts: Any, floor: float, window: float, impossible: Any) -> str | None:
    """Where a cell's own statements differ from what its scenario fixes (:func:`cell_fault`)."""
    if not math.isclose(floor, facts.floor_w, rel_tol=FLOOR_RTOL, abs_tol=0.0):
        return f"states floor_w={floor!r} W but the scenario's level-flight floor is {facts.floor_w:.6g} W"
    if not math.isclose(window, facts.window_s, rel_tol=FLOOR_RTOL, abs_tol=0.0):
        return f"states window_s={window!r} s but the cell's coverage window is {facts.window_s:g} s"
    if impossible is not facts.tmax_zero_impossible:
        return (
            f"states covering.tmax_zero_impossible={impossible!r} but the scenario's covering bound says "
            f"{facts.tmax_zero_impossible}"
        )
    return None


def _design_fault(curve: Any, design: Any) -> str | None:
    """Why a cell's design is none of ``curve``'s (None when it is one): its parameters by name, in
    their allowed ranges and the family's cross-parameter rules (``Curve.check_params``)."""
    import torch

    if not isinstance(design, dict) or list(design) != list(curve.param_names):
        return f"holds a design {design!r} that is not one of curve={curve.name}'s ({', '.join(curve.param_names)})"
    values = list(design.values())
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return f"holds a design {design!r} that is not one of curve={curve.name}'s (numbers by parameter name)"
    try:
        curve.check_params(torch.tensor([values], dtype=torch.float64))
    except ConfigError as e:
        return f"holds a design the family does not allow: {e}"
    return None


def _certificate_fault(curve: Any, row: dict[str, Any]) -> str | None:
    """Why a validated design's ``certificate`` is not the one its design gives (None when it is, or
    when it holds none and its family gives none), or a certified design reads a hole on the grid."""
    import torch

    from uavrl.physics.certificate import certify

    cert = certify(curve, torch.tensor([list(row["design"].values())], dtype=torch.float64))
    want = None if cert is None else cert.to_json()
    got = row.get("certificate")
    if got is not None and not isinstance(got, dict):
        return f"holds a certificate {got!r} that is no certificate (a JSON object, or null)"
    if (want is None) != (got is None) or (
        want is not None
        and (
            got.get("status") != want["status"]
            or got.get("kind") != want["kind"]
            or not _same(got.get("slack_m"), want["slack_m"])
            or not _same(got.get("slack_db"), want["slack_db"])
        )
    ):
        return f"holds a certificate {got!r} its design does not give (it gives {want!r})"
    if want is not None and want["status"] == "certified_feasible" and row["tmax_worst_s"] != 0.0:
        return f"holds a certified design that reads worst T_max {row['tmax_worst_s']!r} s on the grid"
    return None


def _same(a: Any, b: float | None) -> bool:
    """Two slacks (m or dB) equal to rounding, or both null."""
    if a is None or b is None:
        return a is None and b is None
    return isinstance(a, (int, float)) and math.isclose(float(a), b, rel_tol=1e-9, abs_tol=1e-9)


def load_cells(
    out: Path, facts: Callable[[str, dict[str, Any]], Any] | None = None
) -> dict[tuple[str, tuple[Any, ...]], dict[str, Any]]:
    """Every finished cell under ``out/cells``: (family folder, cell key) -> its cell.json. A file
    that cannot be read or reported (:func:`cell_fault`, against ``facts(family folder, cell)``
    where that gives the cell's facts) is refused with one line naming it."""
    found: dict[tuple[str, tuple[Any, ...]], dict[str, Any]] = {}
    root = out / CELLS
    if not root.is_dir():
        return found
    for f in sorted(root.glob("*/*/cell.json")):
        if any(p.is_symlink() for p in (f.parent.parent, f.parent, f)) or not f.is_file():
            raise ConfigError(
                f"{f}: not a plain file in a cell's folder: remove that cell's folder (a re-run computes it again)"
            )
        try:
            obj = json.loads(RunFolder(f.parent).read_text(f.name))  # (never through a link)
        except (OSError, ValueError) as e:
            obj, why = None, f"is not readable JSON ({e})"
        else:
            why = cell_fault(obj)
        if why is None and facts is not None:
            try:
                why = cell_fault(obj, facts(f.parent.parent.name, obj["cell"]))
            except ConfigError as e:
                why = f"holds a cell that is no scenario of this plan ({e})"
        if why:
            raise ConfigError(
                f"cell file {f}: {why}: remove that cell's folder (a re-run of the plan computes it again)"
            )
        found[(f.parent.parent.name, cell_key(obj["cell"]))] = obj
    return found


def preference(within_flight_limits: bool | None, power_w: float) -> tuple[bool, float]:
    """How answers that meet a cap rank (least first): a design within the fixed-wing flight limits
    before one outside them (None: not known, ranked as within), then the least average power (W)."""
    return within_flight_limits is False, power_w


def preference_of(a: dict[str, Any]) -> tuple[bool, float]:
    """:func:`preference` of a found answer."""
    return preference(a.get("within_flight_limits"), a["avg_power_w"])


def answer(
    cells: dict[str, dict[str, Any] | None], cap: float, physics: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The least-power design (within the flight limits where one is: :func:`preference`) of every
    family's cell (family -> cell.json, None when it has not run)
    whose validated worst T_max is <= ``cap`` s, and of the cell's certified formation
    (``physics["formation"]``, :func:`cell_physics`: T_max = 0 certified, so it meets every cap; it
    answers where its power is at most the families' best); see the module's statuses. ``physics``'s
    covering bound decides certified infeasibility where no family's cell states one."""
    done = {f: c for f, c in cells.items() if c is not None}
    covering = [c["covering"] for c in done.values()] + ([physics["covering"]] if physics else [])
    if cap == 0.0 and any(c["tmax_zero_impossible"] for c in covering):
        reads = [f for f, c in done.items() for r in c["validated"] if r["tmax_worst_s"] == 0.0]
        return {
            "status": "certified_infeasible",
            "statement": covering[0]["statement"],
            "grid_reads_zero": sorted(set(reads)),
        }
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
            within = (r.get("flight") or {}).get("within_limits")
            if t <= cap + TIME_SLACK_S and (best is None or preference(within, p) < preference_of(best)):
                floor = c["floor_w"]
                best = {
                    "status": "found",
                    "family": family,
                    "curve": c.get("curve"),
                    "design": r["design"],
                    "avg_power_w": p,
                    "tmax_worst_s": t,
                    "gap_to_floor_w": p - floor,
                    "gap_to_floor_pct": 100.0 * (p - floor) / floor,
                    "within_flight_limits": within,
                    "channel_labels": c["scenario"]["channels"],
                }
                cert = r.get("certificate")
                if cert is not None and cert["status"] == "certified_feasible":  # T_max = 0 off the grid too
                    best["certified"] = True
                    best["certificate"] = {
                        "kind": cert["kind"],
                        "slack_m": cert["slack_m"],
                        "slack_db": cert.get("slack_db"),
                    }
    formation = None if physics is None else physics.get("formation")
    if formation is not None and (best is None or preference_of(formation) <= preference_of(best)):
        return formation  # on a tie the certified design answers (its T_max = 0 holds off the grid too)
    if best is not None:
        return best
    return {
        "status": "not_found",
        "least_tmax_s": None if least is None else least[0],
        "least_tmax_family": None if least is None else least[1],
    }


def fewest_uavs(rows: list[dict[str, Any]], uavs: tuple[int, ...], lower: int | None = None) -> dict[str, Any]:
    """For one (requirement, K, rho, H, cap): the fewest N of ``uavs`` with a found design, the
    largest N up to which every fleet of the plan is certified infeasible (None: none is), and
    whether that fewest is ``exact``: the proven ``lower`` bound on N for full coverage
    (:func:`uavrl.physics.formations.fewest_lower_bound`) equals it and its cell has a certified
    formation (a row's ``certified``: T_max = 0 holds over the continuum cell, not just on a grid)."""
    by_n = {r["N"]: r["answer"]["status"] for r in rows}
    found = [n for n in uavs if by_n.get(n) == "found"]
    certified = None
    for n in uavs:
        if by_n.get(n) != "certified_infeasible":
            break
        certified = n
    fewest = found[0] if found else None
    sure = {r["N"] for r in rows if r.get("certified")}
    return {
        "fewest": fewest,
        "certified_infeasible_up_to": certified,
        "lower_bound": lower,
        "exact": fewest is not None and fewest == lower and fewest in sure,
        "complete": all(by_n.get(n) not in (None, "missing") for n in uavs if not found or n <= found[0]),
    }


def formation_answer(f: Any, scenario: Any, command: str, validated: dict[str, Any]) -> dict[str, Any]:
    """A certified formation ``f`` (:class:`uavrl.physics.formations.Formation`) in ``scenario``'s
    cell as a found answer: T_max = 0 (certified over the continuum cell), its power (W) and gap to
    the level-flight floor, its certificate (kind, slack in m), beside it what its design read at
    the report resolution (``validated``: :class:`uavrl.plan.cell.FormationValidator`), its design
    (positions at t = 0 in m, laps per period, period in s) and the ``command`` that evaluates it."""
    floor = scenario.level_flight_min_power
    return {
        "status": "found",
        "family": FORMATION,
        "certified": True,
        "certificate": {"kind": f.kind, "slack_m": f.slack_m},
        "validated": validated,
        "design": {
            "centres_m": [[float(x), float(y)] for x, y in f.centres],
            "harmonic": [int(m) for m in f.harmonic],
            "tau_s": f.tau_s,
        },
        "avg_power_w": f.power_w,
        "tmax_worst_s": 0.0,
        "gap_to_floor_w": f.power_w - floor,
        "gap_to_floor_pct": 100.0 * (f.power_w - floor) / floor,
        "within_flight_limits": f.within,
        "speeds_mps": [f.speed_min_mps, f.speed_max_mps],
        "load_factor_max": f.load_factor_max,
        "channel_labels": None,
        "command": command,
    }


def cell_physics(
    s: PlanSettings,
    scenario: Any,
    flight: Any,
    extra: tuple[str, ...] = (),
    validator: Any = None,
    progress: Callable[[int], None] | None = None,
) -> dict[tuple[Any, ...], dict[str, Any]]:
    """For every cell of the plan (by :func:`key_of`), what its scenario fixes without any grid, from
    the plan's ``scenario`` constants and ``flight`` limits: the covering bound, the level-flight
    floor (W), the coverage radius (m), the proven lower bound on N for full coverage, and on own
    channels with an SNR requirement its certified formation as an answer (:func:`formation_answer`;
    None where none certifies, or where ``flight.enforce`` and it leaves the limits), validated at
    the report resolution by ``validator`` (a :class:`uavrl.plan.cell.FormationValidator`; None: one
    of the plan's config without overrides), ``progress(1)`` after each such cell. ``extra``: the plan's
    overrides a pasted formation command needs too (other physics, the report resolution)."""
    import dataclasses

    from uavrl.physics.bounds import covering_bound
    from uavrl.physics.formations import fewest_lower_bound, formation_command, formation_of
    from uavrl.plan.cell import FormationValidator
    from uavrl.plan.settings import MAX_UAVS

    validator = FormationValidator() if validator is None else validator
    out = {}
    for cell in expected_cells(s):
        values = cell.scenario_values()
        if values["channels"] is not None:
            values["channels"] = tuple(values["channels"])
        sc = dataclasses.replace(scenario, **values)
        facts = {
            "covering": covering_bound(sc),
            "floor_w": sc.level_flight_min_power,
            "coverage_radius_m": sc.coverage_radius,
            "lower": fewest_lower_bound(sc.coverage_radius / sc.rho, MAX_UAVS),
            "formation": None,
        }
        if cell.channels == 0 and cell.mode == "snr":
            f = formation_of(cell.N, sc, flight.v_min, flight.v_max, flight.load_max)
            if f is not None and (f.within or not flight.enforce):
                command = formation_command(f, sc, extra)
                facts["formation"] = formation_answer(f, sc, command, validator(command, cell.N, f.power_w, cell.label))
            if progress is not None:
                progress(1)
        for a in assignments_of(cell, s):
            out[key_of(cell, a)] = facts
    return out


def design_command(
    curve: str, design: dict[str, float], cell: CellSettings, assignment: str = "", extra: tuple[str, ...] = ()
) -> str:
    """The ``python -m uavrl.evaluate`` command of a family's ``design`` (parameter -> value) in
    ``cell``'s scenario (every ``scenario.*`` the cell sets), then ``extra`` (the plan's other
    physics and its report resolution), each quoted for a POSIX shell; values in full (repr)."""
    import shlex

    scenario = _scenario_words(cell, assignment)
    if curve == "formation" and "turns1" in design:  # the rings: each UAV its own r, laps, angle: circles
        return rings_command(design, " ".join(shlex.quote(w) for w in scenario), extra)
    words = [
        f"curve={curve}",
        *(f"curve.{k}={float(v)!r}" for k, v in design.items()),
        *scenario,
        *extra,
    ]
    return "python -m uavrl.evaluate " + " ".join(shlex.quote(w) for w in words)


def _scenario_words(cell: CellSettings, assignment: str) -> list[str]:
    """Every ``scenario.*`` override ``cell`` (with ``assignment``) sets, unquoted."""
    import dataclasses

    values = dataclasses.replace(cell, assignment=assignment).scenario_values()
    return [f"scenario.{k}={_hydra(v)}" for k, v in values.items()]


def rings_command(design: dict[str, float], scenario: str, extra: tuple[str, ...] = ()) -> str:
    """The ``python -m uavrl.evaluate`` command (curve=fourier circles,
    :func:`uavrl.physics.formations.circles_command`) of a design of the formation family with
    ``curve.per_uav=[r,turns,theta]`` (``r1..rN`` m, ``turns1..turnsN`` whole laps per period,
    ``theta1..thetaN`` rad, ``tau`` s), with the quoted ``scenario`` words and ``extra`` overrides."""
    import numpy as np

    from uavrl.physics.formations import circles_command

    n = sum(1 for k in design if k.startswith("turns"))
    r = np.array([design[f"r{i}"] for i in range(1, n + 1)], dtype=np.float64)
    theta = np.array([design[f"theta{i}"] for i in range(1, n + 1)], dtype=np.float64)
    laps = np.array([int(round(design[f"turns{i}"])) for i in range(1, n + 1)])
    centres = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)
    return circles_command(centres, laps, float(design["tau"]), " " + scenario, extra)


def _hydra(value: Any) -> str:
    """A scenario value as a Hydra override's value (None: null; a list without spaces)."""
    if value is None:
        return "null"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(str(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def plan_report(
    s: PlanSettings,
    found: dict[tuple[str, tuple[Any, ...]], dict[str, Any]],
    physics: dict[tuple[Any, ...], dict[str, Any]] | None = None,
    extra: tuple[str, ...] = (),
) -> dict[str, Any]:
    """The plan's answers (what plan.json holds) from the finished cells ``found`` and each cell's
    :func:`cell_physics` (``physics``; None: the families' cells alone, no formations). Every found
    answer carries the ``command`` that evaluates its design (:func:`design_command` with ``extra``,
    or the formation's own)."""
    families = [family_label(f, s) for f in s.families]
    cells_out = []
    for cell in expected_cells(s):
        per = {
            f"{f}{SEP}{a}" if a else f: found.get((f, key_of(cell, a)))
            for f in (family_label(g, s) for g in families_of(cell, s))
            for a in assignments_of(cell, s)
        }
        phys = None if physics is None else physics[key_of(cell, assignments_of(cell, s)[0])]
        any_cell = next((c for c in per.values() if c is not None), None)
        entry = {
            "N": cell.N,
            "requirement": cell.requirement,
            "channels": cell.channels,
            "rho": cell.rho,
            "H": cell.H,
            "scenario": None if any_cell is None else any_cell["scenario"],
            "covering": (
                any_cell["covering"]["static_cover"]
                if any_cell is not None
                else None
                if phys is None
                else phys["covering"]["static_cover"]
            ),
            "floor_w": any_cell["floor_w"] if any_cell is not None else None if phys is None else phys["floor_w"],
            "fronts": {f: None if c is None else len(c["validated"]) for f, c in per.items()},
            "formation": None if phys is None else phys["formation"],
            "answers": {repr(float(cap)): answer(per, float(cap), phys) for cap in s.caps},
        }
        for a in entry["answers"].values():
            if a["status"] == "found" and a["family"] != FORMATION and a.get("curve"):
                a["command"] = design_command(a["curve"], a["design"], cell, a["family"].partition(SEP)[2], extra)
        cells_out.append(entry)
    fewest = []
    for req, k, rho, h in itertools.product(s.requirements, s.channels, s.rho, s.H):
        group = [c for c in cells_out if (c["requirement"], c["channels"], c["rho"], c["H"]) == (req, k, rho, h)]
        lower = None
        if physics is not None and group:
            first = next(c for c in expected_cells(s) if (c.requirement, c.channels, c.rho, c.H) == (req, k, rho, h))
            lower = physics[key_of(first, assignments_of(first, s)[0])]["lower"]
        for cap in s.caps:
            rows = [
                {
                    "N": c["N"],
                    "answer": c["answers"][repr(float(cap))],
                    "certified": c["formation"] is not None or any(a.get("certified") for a in c["answers"].values()),
                }
                for c in group
            ]
            got = fewest_uavs(rows, tuple(n for n in s.uavs if n >= k), lower if cap == 0.0 else None)
            at = next((r["answer"] for r in rows if r["N"] == got["fewest"]), {})
            fewest.append(
                {
                    "requirement": req,
                    "channels": k,
                    "rho": rho,
                    "H": h,
                    "cap_s": float(cap),
                    **got,
                    "within_flight_limits": at.get("within_flight_limits"),
                }
            )
    missing = sorted(
        {
            f"{f}/{c['N']}/{c['requirement']}/{c['channels']}/{c['rho']}/{c['H']}"
            for c in cells_out
            for f, n in c["fronts"].items()
            if n is None
        }
    )
    return {
        "name": s.name,
        "requirement": s.requirement,
        "unit": "dB" if s.requirement == "snr" else "bit/s/Hz",
        "uavs": list(s.uavs),
        "requirements": list(s.requirements),
        "channels": list(s.channels),
        "rho": list(s.rho),
        "H": list(s.H),
        "caps_s": [float(c) for c in s.caps],
        "families": families,
        "assignments": s.assignments,
        "cells": cells_out,
        "fewest_uavs": fewest,
        "missing_cells": len(missing),
    }
