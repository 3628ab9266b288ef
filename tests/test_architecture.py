"""The layers of docs/architecture.md, checked from the imports: physics knows nothing above it, and
no entry point imports another."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "uavrl"
ENTRY_POINTS = ("evaluate", "train", "scan", "optimize", "compare", "frontier", "paper_check", "bench", "reproduce", "plan",
               "amortize")
PHYSICS_MAY_IMPORT = ("uavrl.physics", "uavrl.errors", "uavrl.settings", "uavrl.registry", "uavrl.stop", "uavrl.lazy")


def module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def uavrl_imports(path: Path) -> set[str]:
    """Every ``uavrl...`` module a file imports (absolute imports; the package uses no relative ones)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "uavrl":
            assert node.level == 0, f"{path}: relative import"
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "uavrl")
    return out


def files(under: str) -> list[Path]:
    return sorted((PKG / under).rglob("*.py")) if (PKG / under).is_dir() else [PKG / f"{under}.py"]


@pytest.mark.parametrize("path", files("physics"), ids=lambda p: p.name)
def test_physics_imports_nothing_above_it(path):
    bad = [m for m in uavrl_imports(path) if not m.startswith(PHYSICS_MAY_IMPORT)]
    assert not bad, f"{module_name(path)} imports {bad}"


@pytest.mark.parametrize("entry", ENTRY_POINTS)
def test_no_entry_point_imports_another(entry):
    others = {f"uavrl.{e}" for e in ENTRY_POINTS if e != entry}
    for path in files(entry):
        hits = {m for m in uavrl_imports(path) for o in others if m == o or m.startswith(o + ".")}
        # ``from uavrl import evaluate`` shows as uavrl.evaluate too
        assert not hits, f"{module_name(path)} imports the entry point(s) {sorted(hits)}"


def test_the_checker_sees_a_forbidden_import(tmp_path):
    # the checker itself: an import of an entry point is found
    f = tmp_path / "x.py"
    f.write_text("from uavrl import train\nimport uavrl.physics.coverage\n")
    assert {"uavrl.train", "uavrl.physics.coverage"} <= uavrl_imports(f)


@pytest.mark.parametrize("entry,has,lacks", [
    ("scan", {"scenario", "curve", "problem", "scan", "limits"}, {"agent", "optimizer", "compare", "reproduce", "logger"}),
    ("evaluate", {"scenario", "curve", "energy", "coverage", "limits", "problem", "case"}, {"env", "scan", "agent"}),
    ("reproduce", {"reproduce"}, {"scenario", "curve", "agent"}),
])
def test_help_lists_only_the_groups_an_entry_point_composes(entry, has, lacks):
    import subprocess
    import sys

    from uavrl.schema import entry_groups

    p = subprocess.run([sys.executable, "-m", f"uavrl.{entry}", "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    listed = {line.split(":")[0].strip() for line in p.stdout.split("Config groups")[1].splitlines()[1:]
              if line.startswith("  ")}
    assert listed == set(entry_groups(entry)) and has <= listed and not (lacks & listed), listed


def test_the_orchestrator_returns_the_first_error_as_a_value(tmp_path):
    """compare and reproduce validate every job of every phase in one process; the first error comes
    back as a value naming its phase (not scraped from a child's stderr), and nothing is written."""
    from uavrl.orchestrator import Phase, PhaseError, validate

    good = Phase("a", "evaluate", ("coverage.grid_n=11,21", "coverage.dt=10", f"hydra.sweep.dir={tmp_path / 'a'}"))
    bad = Phase("b", "scan", ("scan.n=0", f"hydra.sweep.dir={tmp_path / 'b'}"))
    v = validate([good], [])
    assert v.jobs == 2 and v.error is None
    v = validate([good, bad, good], [])
    n, error = v.jobs, v.error
    assert n == 2 and isinstance(error, PhaseError) and error.phase == "b"
    assert "scan.n=0" in error.message and str(error).startswith("phase b: ")
    assert list(tmp_path.iterdir()) == []


def test_compare_and_reproduce_share_the_one_phase_type():
    from uavrl.compare import CompareSettings, comparison_phases
    from uavrl.config import compose, settings
    from uavrl.orchestrator import Phase
    from uavrl.reproduce.plan import commands
    from uavrl.reproduce.reproduce_settings import ReproduceSettings

    assert all(isinstance(p, Phase) for p in commands(ReproduceSettings()))
    c = settings(CompareSettings, compose("compare", []).compare, "compare")
    assert [p.name for p in comparison_phases(c, []) if isinstance(p, Phase)] == ["truth", "jobs"]
