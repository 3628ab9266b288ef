"""Designs from a CSV file: a header naming the curve's parameters, one design per row.

Accepted: UTF-8 (with or without the byte-order mark spreadsheets write) and UTF-16 with its mark;
columns in any order; blank lines. Numbers are plain decimals (``0.77``, ``-3``, ``1e3``): Python's
``1_3`` or ``nan`` are refused. Every problem is one :class:`~uavrl.core.errors.ConfigError` naming the
file, the line as an editor counts it, and the column.
"""

from __future__ import annotations

import codecs
import csv
import io
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.physics import Curve

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
MAX_BYTES = 2**31
"""Largest designs file read (2 GiB)."""


def _text(path: Path, key: str) -> str:
    raw = path.read_bytes()
    for bom, enc in ((codecs.BOM_UTF8, "utf-8-sig"), (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16")):
        if raw.startswith(bom):
            break
    else:
        enc = "utf-8"
    try:
        return raw.decode(enc)
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{key}={str(path)!r} is not UTF-8 or UTF-16 text (byte {e.start}: {e.reason}); save it as UTF-8 CSV"
        ) from None


SHOWN_NAMES = 12
"""Column lists longer than this are shown by their ends and their count (fourier has 71)."""


def _names(names: tuple[str, ...] | list[str]) -> str:
    shown = [ascii(n)[1:-1] for n in names]
    if len(shown) <= SHOWN_NAMES:
        return ",".join(shown)
    return f"{','.join(shown[:3])},...,{shown[-1]} ({len(shown)} columns)"


def header_fault(header: list[str], curve: Curve) -> str | None:
    """What is wrong with a designs file's ``header`` for ``curve``, naming the culprit column (None:
    nothing). tau and the per-UAV schedule groups (T1..TN, theta1..thetaN) may be left out, each
    group as a whole (its columns are then the run's ``curve.*``); every other parameter is required."""
    names = curve.param_names
    unknown = [c for c in header if c not in names]
    if unknown:
        return f"column {_names(unknown[:1])} is no parameter of curve={curve.name}"
    twice = [c for c in header if header.count(c) > 1]
    if twice:
        return f"column {_names(twice[:1])} is given twice"
    optional = curve.params[len(curve.own_names) : curve.tau_index]
    missing = [n for n in names if n not in header and n not in {p.name for p in optional} | {names[curve.tau_index]}]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        return f"column {_names(missing[:1])}{more} is missing"
    for group in dict.fromkeys(p.group for p in optional):
        members = [p.name for p in optional if p.group == group]
        given = [m for m in members if m in header]
        if given and len(given) < len(members):
            lacking = [m for m in members if m not in header]
            return (
                f"column {_names(lacking[:1])} of group {group} is missing ({_names(given)} given): give all "
                f"{len(members)} columns of a per-UAV group or none"
            )
    return None


def load_designs(path: str | os.PathLike, curve: Curve, key: str = "designs", default: Tensor | None = None) -> Tensor:
    """Read a CSV of designs for ``curve``; returns (B, D) float64, in file order. A header
    without ``tau`` (or without the per-UAV schedule parameters of ``curve.per_uav``) gives every
    design those of ``default`` (1, D) (the run's ``curve.*``; None: the family's defaults, Table 1's tau)."""
    p = Path(path)
    names = curve.param_names
    if not p.is_file():
        raise ConfigError(f"{key}={str(path)!r}: no such file")
    if p.stat().st_size > MAX_BYTES:
        raise ConfigError(f"{key}={str(path)!r} is larger than {MAX_BYTES // 2**30} GiB: split it")
    text = _text(p, key)
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[tuple[int, list[str]]] = []
    try:
        for row in reader:
            if any(c.strip() for c in row):
                rows.append((reader.line_num, row))
    except csv.Error as e:
        raise ConfigError(f"{key}={str(path)!r} line {reader.line_num}: {e}") from None
    if not rows:
        raise ConfigError(f"{key}={str(path)!r} is empty: need a header {','.join(names)} and rows")
    header = [c.strip() for c in rows[0][1]]
    fault = header_fault(header, curve)
    if fault:
        left_out = (
            "tau, or a whole per-UAV group: at their curve.* values"
            if curve.per_uav
            else "tau: every design at curve.tau"
        )
        raise ConfigError(
            f"{key}={str(path)!r} has columns {_names(header)}: allowed {_names(names)} for "
            f"curve={curve.name} (without {left_out}); {fault}"
        )
    names = tuple(n for n in curve.param_names if n in header)
    cols = [header.index(n) for n in names]
    if len(rows) == 1:
        raise ConfigError(f"{key}={str(path)!r} has a header but no rows")
    out = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ConfigError(f"{key}={str(path)!r} line {line}: expected {len(header)} values, got {len(row)}")
        values = []
        for name, c in zip(names, cols):
            cell = row[c].strip()
            if not NUMBER.fullmatch(cell):
                raise ConfigError(f"{key}={str(path)!r} line {line} column {name}: {cell!r} is not a number")
            values.append(float(cell))
        out.append(values)
    given_rows = torch.tensor(out, dtype=torch.float64)
    base = curve.default_design() if default is None else default.reshape(1, curve.dim).to(torch.float64)
    params = base.expand(given_rows.shape[0], -1).clone()
    params[:, [curve.param_names.index(n) for n in names]] = given_rows
    lines = [line for line, _ in rows[1:]]
    curve.check_params(params, where=lambda row: f"{key}={str(path)!r} line {lines[row]}: ")
    return params
