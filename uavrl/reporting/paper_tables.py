"""The paper's reported numbers, from the package's one data file (``uavrl/data/paper_tables.csv``).

One row per design the paper reports (Tables 2-5; the figures that show it): its problem, curve,
parameters (``k, zeta`` for spirals in rad, ``a, b`` for ovals in m), average power in W, worst
T_max in s and, for P4, the cap T_th in s. Used by the reports, the landscape plots and the tests.
ζ is stored in radians (the paper writes multiples of pi: 4.2705 pi = 13.41633514).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources


@dataclass(frozen=True)
class PaperRow:
    id: str
    table: str
    figures: tuple[int, ...]
    problem: str
    curve: str
    label: str
    design: dict[str, float]
    power_w: float
    tmax_s: float
    t_th_s: float | None
    text_tmax_s: float | None  # where the paper's text quotes another T_max for the same design


def paper_rows() -> list[PaperRow]:
    """Every design the paper reports, in table order."""
    text = resources.files("uavrl.data").joinpath("paper_tables.csv").read_text()
    out = []
    for r in csv.DictReader(text.splitlines()):
        design = {k: float(r[k]) for k in ("k", "zeta", "a", "b", "tau") if r[k]}  # tau (s): the tables' column
        out.append(
            PaperRow(
                r["id"],
                r["table"],
                tuple(int(f) for f in r["figures"].split(";") if f),
                r["problem"],
                r["curve"],
                r["label"],
                design,
                float(r["power_w"]),
                float(r["tmax_s"]),
                float(r["t_th_s"]) if r["t_th_s"] else None,
                float(r["text_tmax_s"]) if r["text_tmax_s"] else None,
            )
        )
    return out


def paper_designs(problem: str, curve: str) -> list[PaperRow]:
    """The paper's designs for ``problem`` (P1 ... P4) on ``curve``."""
    return [r for r in paper_rows() if r.problem == problem and r.curve == curve]
