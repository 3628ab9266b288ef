"""Designs from a CSV file: a header naming the curve's parameters, one design per row.

Accepted: UTF-8 (with or without the byte-order mark spreadsheets write) and UTF-16 with its mark;
columns in any order; blank lines. Numbers are plain decimals (``0.77``, ``-3``, ``1e3``): Python's
``1_3`` or ``nan`` are refused. Every problem is one :class:`~uavrl.errors.ConfigError` naming the
file, the line as an editor counts it, and the column.
"""

from __future__ import annotations

import codecs
import csv
import io
import os
import re
from pathlib import Path

import torch
from torch import Tensor

from uavrl.errors import ConfigError
from uavrl.physics import Curve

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
        raise ConfigError(f"{key}={str(path)!r} is not UTF-8 or UTF-16 text (byte {e.start}: {e.reason}); "
                          "save it as UTF-8 CSV") from None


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
    # tau and the per-UAV schedule parameters may be left out: they are then the run's (``default``)
    optional = {curve.param_names[curve.tau_index], *curve.param_names[len(curve.own_names):curve.tau_index]}
    given = [n for n in curve.param_names if n in header]
    if sorted(header) != sorted(given) or not set(curve.param_names) - optional <= set(header):
        shown = ",".join(ascii(c)[1:-1] for c in header)
        left_out = "tau and the per-UAV parameters: at their curve.* values" if curve.per_uav else "tau: every design at curve.tau"
        raise ConfigError(f"{key}={str(path)!r} has columns {shown}: allowed {','.join(names)} for curve={curve.name} "
                          f"(without {left_out})")
    names = tuple(given)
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
