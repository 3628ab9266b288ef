"""From the Hydra config tree (``conf/``) to validated physics objects.

Shared by every entry point, so each accepts the same physics overrides: ``scenario.*``,
``curve.*``, ``energy.*``, ``coverage.*``. Composition errors (unknown keys, unknown group options)
and range errors all surface as one-line :class:`~uavrl.errors.ConfigError` messages.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from uavrl.errors import ConfigError, as_number, check_choice
from uavrl.physics import CURVES, CoverageSpec, Curve, EnergySpec, Scenario, make_curve
from uavrl.physics.coverage import resolve_backend
from uavrl.physics.energy import resolve_method

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
CURVE_OPTIONS = {"spiral": ("wrap",), "oval": ("schedule", "traverse")}


@dataclass
class Physics:
    """Everything needed to evaluate designs: the scenario, the curve and the two resolutions."""

    scenario: Scenario
    curve: Curve
    energy: EnergySpec
    coverage: CoverageSpec
    params: torch.Tensor  # (1, 2): the design named in ``curve.*``
    device: str


def one_line(exc: BaseException) -> str:
    """Squash an exception's message onto one line, keeping Hydra's useful parts."""
    msg = str(exc)
    m = re.search(r"Could not override '([^']+)'", msg)
    if m:
        return f"unknown config key '{m.group(1)}' (run with --help, or see conf/)"
    m = re.search(r"Could not find '([^']+)'\s+Available options in '([^']+)':(.*?)(Config search path|$)", msg, re.S)
    if m:
        opts = ", ".join(m.group(3).split())
        return f"unknown option {m.group(2)}={m.group(1).split('/')[-1]}: allowed {opts}"
    return " ".join(line.strip() for line in msg.splitlines() if line.strip())


def check_keys(node: DictConfig, prefix: str, allowed: tuple[str, ...] | set[str]) -> None:
    """Raise ConfigError for the first key of ``node`` not in ``allowed`` (e.g. added with ``+``)."""
    for k in node:
        if k not in allowed:
            raise ConfigError(f"unknown config key '{prefix}{k}': allowed {', '.join(sorted(allowed))}")


def compose(config_name: str, overrides: list[str], return_hydra_config: bool = False) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with command-line overrides; ConfigError on any problem."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            return hydra_compose(config_name, overrides=overrides, return_hydra_config=return_hydra_config)
    except Exception as exc:  # Hydra raises several types; all mean "bad command line"
        raise ConfigError(one_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()


def _section(cfg: DictConfig, key: str, cls: type) -> Any:
    node = OmegaConf.to_container(cfg[key], resolve=True)
    check_keys(cfg[key], f"{key}.", {f.name for f in fields(cls)})
    return cls(**node)


def build_physics(cfg: DictConfig) -> Physics:
    """Validate the physics part of a composed config and build the objects it names."""
    scenario = _section(cfg, "scenario", Scenario)
    name = check_choice("curve.name", cfg.curve.name, CURVE_OPTIONS)
    check_keys(cfg.curve, "curve.", {"name", "box", *CURVES[name].param_names, *CURVE_OPTIONS[name]})
    options = {k: str(cfg.curve[k]) for k in CURVE_OPTIONS[name]}
    curve = make_curve(name, scenario, **options)
    energy = _section(cfg, "energy", EnergySpec)
    resolve_method(name, energy.method)
    spec = _section(cfg, "coverage", CoverageSpec)
    params = torch.tensor(
        [[as_number(f"curve.{p}", cfg.curve[p]) for p in curve.param_names]], dtype=torch.float64
    )
    curve.check_params(params)
    device = check_choice("device", str(cfg.get("device", "cpu")), ("cpu", "cuda"))
    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available: allowed device=cpu")
    resolve_backend(spec.backend, device, scenario.N)  # check coverage.backend before any run folder
    return Physics(scenario, curve, energy, spec, params, device)


def load_designs(path: str | os.PathLike, curve: Curve) -> torch.Tensor:
    """Read a CSV of designs with header ``k,zeta`` (spiral) or ``a,b`` (oval); returns (B, 2).

    Raises ConfigError naming the file, line and column of the first problem.
    """
    names = curve.param_names
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"designs={str(path)!r}: no such file")
    with p.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    if not rows:
        raise ConfigError(f"designs={str(path)!r} is empty: need a header {','.join(names)} and rows")
    header = [c.strip() for c in rows[0]]
    if sorted(header) != sorted(names):
        raise ConfigError(
            f"designs={str(path)!r} has columns {','.join(header)}: allowed {','.join(names)} for curve={curve.name}"
        )
    cols = [header.index(n) for n in names]
    if len(rows) == 1:
        raise ConfigError(f"designs={str(path)!r} has a header but no rows")
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ConfigError(f"designs={str(path)!r} line {line}: expected {len(header)} values, got {len(row)}")
        out.append([as_number(f"designs line {line} column {names[j]}", row[c]) for j, c in enumerate(cols)])
    params = torch.tensor(out, dtype=torch.float64)
    curve.check_params(params, where=f"designs={str(path)!r} data row {{row}}: ")
    return params
