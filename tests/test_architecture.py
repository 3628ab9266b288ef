"""The layers of docs/architecture.md, checked from the imports: physics knows nothing above it, and
no entry point imports another."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "uavrl"
ENTRY_POINTS = (
    "evaluate",
    "train",
    "scan",
    "optimize",
    "compare",
    "frontier",
    "paper_check",
    "bench",
    "reproduce",
    "plan",
    "amortize",
)
PHYSICS_MAY_IMPORT = (
    "uavrl.physics",
    "uavrl.core.errors",
    "uavrl.core.settings",
    "uavrl.core.registry",
    "uavrl.core.stop",
    "uavrl.core.lazy",
)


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


@pytest.mark.parametrize(
    "entry,has,lacks",
    [
        (
            "scan",
            {"scenario", "curve", "problem", "scan", "limits"},
            {"agent", "optimizer", "compare", "reproduce", "logger"},
        ),
        (
            "evaluate",
            {"scenario", "curve", "energy", "coverage", "limits", "problem", "case"},
            {"env", "scan", "agent"},
        ),
        ("reproduce", {"reproduce"}, {"scenario", "curve", "agent"}),
    ],
)
def test_help_lists_only_the_groups_an_entry_point_composes(entry, has, lacks):
    import subprocess
    import sys

    from uavrl.configuration.schema import entry_groups

    p = subprocess.run([sys.executable, "-m", f"uavrl.{entry}", "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    listed = {
        line.split(":")[0].strip()
        for line in p.stdout.split("Config groups")[1].splitlines()[1:]
        if line.startswith("  ")
    }
    assert listed == set(entry_groups(entry)) and has <= listed and not (lacks & listed), listed


def test_the_orchestrator_returns_the_first_error_as_a_value(tmp_path):
    """compare and reproduce validate every job of every phase in one process; the first error comes
    back as a value naming its phase (not scraped from a child's stderr), and nothing is written."""
    from uavrl.shell.orchestrator import Phase, PhaseError, validate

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
    from uavrl.compare.__main__ import comparison_phases
    from uavrl.compare.settings import CompareSettings
    from uavrl.configuration.config import compose, settings
    from uavrl.shell.orchestrator import Phase
    from uavrl.reproduce.plan import commands
    from uavrl.reproduce.reproduce_settings import ReproduceSettings

    assert all(isinstance(p, Phase) for p in commands(ReproduceSettings()))
    c = settings(CompareSettings, compose("compare", []).compare, "compare")
    assert [p.name for p in comparison_phases(c, []) if isinstance(p, Phase)] == ["truth", "jobs"]


# ---- no import cycles; physics as one chain ------------------------------------------------------
# The import graph of the whole package, read from the AST. Every import counts: at module level,
# inside a function, under ``if TYPE_CHECKING:``; ``from a.b import c`` imports the module ``a.b.c``
# where there is one. Packages:
# * an ``__init__`` importing its own submodules (its re-exports) is an edge like any other;
# * a module has no edge to the packages that contain it (they are being imported when it runs), but
#   a name it takes from one (``from uavrl.physics import Scenario`` inside uavrl.physics) is an edge
#   to the submodule that ``__init__`` takes the name from (to the ``__init__`` where it defines it);
# * importing ``a.b.c`` from outside ``a.b`` runs ``a/b/__init__.py`` on the way: an edge to the node
#   ``a.b (module level)``, the imports that ``__init__`` makes when it runs (not those inside its
#   functions, such as a lazy ``__getattr__``: they serve whoever takes names from ``a.b`` itself).

MODULE_LEVEL = " (module level)"


def package_modules(root: Path) -> dict[str, Path]:
    """Module name -> file of every module under the package directory ``root`` (a package under
    its own name: its ``__init__.py``)."""
    out = {}
    for p in sorted(root.rglob("*.py")):
        parts = p.relative_to(root.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def import_statements(tree: ast.Module, module_level: bool = False) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement of a module, or only those that run when it is imported (none inside
    a function's body)."""
    out: list[ast.Import | ast.ImportFrom] = []
    todo: list[ast.AST] = [tree]
    while todo:
        for child in ast.iter_child_nodes(todo.pop()):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                out.append(child)
            elif not (module_level and isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))):
                todo.append(child)
    return out


def _from_base(node: ast.ImportFrom, name: str, is_package: bool) -> str:
    """The absolute module of ``from <module> import ...`` in module ``name`` (a relative one resolved)."""
    if not node.level:
        return node.module or ""
    parts = name.split(".") if is_package else name.split(".")[:-1]
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join([*parts, *([node.module] if node.module else [])])


def _source_of(package: str, name: str, trees: dict[str, ast.Module], modules: dict[str, Path]) -> str:
    """The module the ``__init__`` of ``package`` takes ``name`` from (``from m import name``,
    followed through further packages); ``package`` itself where its ``__init__`` defines it."""
    for node in import_statements(trees[package]):
        if isinstance(node, ast.ImportFrom):
            base = _from_base(node, package, True)
            for a in node.names:
                if (a.asname or a.name) == name:
                    if f"{base}.{a.name}" in modules:
                        return f"{base}.{a.name}"
                    if base in modules and modules[base].name == "__init__.py" and base != package:
                        return _source_of(base, a.name, trees, modules)
                    return base if base in modules else package
    return package


def _edges(name: str, modules: dict[str, Path], trees: dict[str, ast.Module], module_level: bool) -> set[str]:
    top = name.split(".")[0]
    is_package = modules[name].name == "__init__.py"
    parts = name.split(".")
    containing = {".".join(parts[:i]) for i in range(1, len(parts) + is_package)}
    packages = {m for m, p in modules.items() if p.name == "__init__.py"}
    out: set[str] = set()

    def on_the_way(module: str) -> None:
        """The packages above ``module`` whose ``__init__`` runs before it (those not containing ``name``)."""
        bits = module.split(".")
        out.update(
            f"{m}{MODULE_LEVEL}"
            for m in (".".join(bits[:i]) for i in range(1, len(bits)))
            if m in packages and m not in containing
        )

    for node in import_statements(trees[name], module_level):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == top and a.name in modules:
                    on_the_way(a.name)
                    if a.name not in containing:
                        out.add(a.name)
        elif isinstance(node, ast.ImportFrom):
            base = _from_base(node, name, is_package)
            if base.split(".")[0] != top or base not in modules:
                continue
            on_the_way(base)
            for a in node.names:
                if f"{base}.{a.name}" in modules:  # a submodule: the package's __init__ runs on the way
                    out.add(f"{base}.{a.name}")
                    if base not in containing:
                        out.add(f"{base}{MODULE_LEVEL}")
                elif base in containing:
                    out.add(_source_of(base, a.name, trees, modules))
                else:  # a name from a module, or from a package's __init__
                    out.add(base)
    out.discard(name)
    return out


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the modules of the package under ``root`` it imports (the rules above); each
    package also as ``<package> (module level)``."""
    modules = package_modules(root)
    trees = {m: ast.parse(p.read_text(), str(p)) for m, p in modules.items()}
    graph = {m: _edges(m, modules, trees, False) for m in modules}
    graph.update(
        {f"{m}{MODULE_LEVEL}": _edges(m, modules, trees, True) for m, p in modules.items() if p.name == "__init__.py"}
    )
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (``[a, b, ..., a]``, a shortest one through its first module) in each strongly
    connected component of more than one module (Tarjan's algorithm), sorted."""
    return sorted(a_cycle(graph, c) for c in strongly_connected(graph) if len(c) > 1)


def strongly_connected(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of ``graph`` (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            components.append(component)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def a_cycle(graph: dict[str, set[str]], component: set[str]) -> list[str]:
    """A shortest cycle through the first module of a strongly connected ``component``, ``[a, ..., a]``."""
    start = min(component)
    came_from: dict[str, str] = {}
    frontier = [start]
    while start not in came_from:  # breadth first inside the component, back to the start
        reached = []
        for v in frontier:
            for w in sorted(graph[v] & component):
                if w not in came_from:
                    came_from[w] = v
                    reached.append(w)
        frontier = reached
    path = [start, came_from[start]]
    while path[-1] != start:
        path.append(came_from[path[-1]])
    return path[::-1]


def test_the_package_has_no_import_cycles():
    graph = import_graph(PKG)
    lines = []
    for component in sorted((c for c in strongly_connected(graph) if len(c) > 1), key=min):
        cycle = a_cycle(graph, component)
        rest = sorted(component - set(cycle))
        lines.append(" -> ".join(cycle) + (f"  (in one tangle with {', '.join(rest)})" if rest else ""))
    assert not lines, "import cycles:\n" + "\n".join(lines)


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def test_the_checker_finds_a_planted_cycle(tmp_path):
    # a -> b inside a function, b -> a under TYPE_CHECKING: both count
    root = _package(
        tmp_path,
        {
            "a.py": "def f():\n    from pkg.b import x\n    return x\n",
            "b.py": "from typing import TYPE_CHECKING\nx = 1\nif TYPE_CHECKING:\n    import pkg.a\n",
        },
    )
    assert import_graph(root) == {"pkg.a": {"pkg.b"}, "pkg.b": {"pkg.a"}}
    assert import_cycles(import_graph(root)) == [["pkg.a", "pkg.b", "pkg.a"]]


def test_the_checker_reads_package_inits_as_python_runs_them(tmp_path):
    files = {
        "__init__.py": "from pkg.a import A\nfrom pkg.b import B\n",
        "a.py": "A = 1\n",
        "b.py": "from pkg import a\nfrom pkg.a import A\nB = A\n",
        "c.py": "import pkg.b\n",
        "sub/__init__.py": "from pkg.sub.d import D\n\n\ndef __getattr__(name):\n    from pkg.sub import e\n"
        "    return e.E\n",
        "sub/d.py": "D = 1\n",
        "sub/e.py": "from pkg.f import F\nE = F\n",
        "f.py": "from pkg.sub.d import D\nF = D\n",
    }
    graph = import_graph(_package(tmp_path, files))
    # an __init__ re-exporting its submodules makes none of them cyclic; the lazy one of pkg.sub is
    # not run by pkg.f's way to pkg.sub.d
    assert graph["pkg"] == graph[f"pkg{MODULE_LEVEL}"] == {"pkg.a", "pkg.b"}
    assert graph["pkg.b"] == {"pkg.a"} and graph["pkg.c"] == {"pkg.b"}
    assert graph["pkg.sub"] == {"pkg.sub.d", "pkg.sub.e"} and graph[f"pkg.sub{MODULE_LEVEL}"] == {"pkg.sub.d"}
    assert graph["pkg.f"] == {f"pkg.sub{MODULE_LEVEL}", "pkg.sub.d"} and graph["pkg.sub.e"] == {"pkg.f"}
    assert import_cycles(graph) == []
    # an __init__ that imports a submodule when it runs: importing pkg.f first fails in Python
    files["sub/__init__.py"] = "from pkg.sub.d import D\nfrom pkg.sub.e import E\n"
    graph = import_graph(_package(tmp_path, files))
    assert import_cycles(graph) == [["pkg.f", f"pkg.sub{MODULE_LEVEL}", "pkg.sub.e", "pkg.f"]]
    # a name taken through the package is an import of the sibling it comes from ...
    files["sub/__init__.py"] = "from pkg.sub.d import D\n"
    files["a.py"] = "def f():\n    from pkg import B\n    return B\n\n\nA = 1\n"
    graph = import_graph(_package(tmp_path, files))
    assert graph["pkg.a"] == {"pkg.b"} and import_cycles(graph) == [["pkg.a", "pkg.b", "pkg.a"]]
    # ... and one the __init__ defines itself an import of the __init__
    files["__init__.py"] += "VERSION = 1\n"
    files["a.py"] = "def f():\n    from pkg import VERSION\n    return VERSION\n\n\nA = 1\n"
    graph = import_graph(_package(tmp_path, files))
    assert graph["pkg.a"] == {"pkg"} and import_cycles(graph) == [["pkg", "pkg.a", "pkg"]]


PHYSICS_CHAIN = (
    "threads",
    "allocator",
    "kinematics",
    "scenario",
    "energy",
    "curves.base",
    "curves.registry",
    "curves.spiral",
    "curves.oval",
    "curves.fourier",
    "curves.formation",
    "curves",
    "flight",
    "bounds",
    "certificate",
    "formations",
    "outage",
    "interference",
    "native",
    "coverage",
    "evaluator",
    "reference",
    "",
)
"""Every module of uavrl.physics (``""``: its ``__init__``), each importing only modules before it
(docs/architecture.md): the motion types, Table 1, power, the families, then the outage runs both
coverage rules share, the shared-channel rule, the C kernel, coverage, the evaluator."""


def test_physics_is_one_chain():
    graph = import_graph(PKG)
    chain = [f"uavrl.physics.{m}".rstrip(".") for m in PHYSICS_CHAIN]
    physics = {m for m in graph if m.split(".")[:2] == ["uavrl", "physics"] and not m.endswith(MODULE_LEVEL)}
    assert set(chain) == physics, (
        f"place in PHYSICS_CHAIN: {sorted(physics - set(chain))}; no longer there: {sorted(set(chain) - physics)}"
    )
    for i, m in enumerate(chain):
        later = sorted({w.removesuffix(MODULE_LEVEL) for w in graph[m]} & set(chain[i:]))
        assert not later, f"{m} imports {later}, after it in PHYSICS_CHAIN"


# ---- Hydra's internals behind one adapter ------------------------------------------------------------
HYDRA_ADAPTER = "uavrl.configuration.hydra_adapter"


def hydra_internal_imports(path: Path) -> set[str]:
    """The ``hydra._internal...`` modules a file imports (at module level, in functions, anywhere)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        out.update(n for n in names if n == "hydra._internal" or n.startswith("hydra._internal."))
    return out


def test_only_the_adapter_imports_hydras_internals():
    """The command shell's uses of Hydra's internals live in uavrl/configuration/hydra_adapter.py, where each has a
    contract test (tests/test_hydra_adapter.py); the rest of the package uses Hydra's public API."""
    offenders = {
        module_name(p): sorted(hydra_internal_imports(p))
        for p in sorted(PKG.rglob("*.py"))
        if module_name(p) != HYDRA_ADAPTER and hydra_internal_imports(p)
    }
    assert not offenders, f"import hydra._internal only in {HYDRA_ADAPTER}: {offenders}"
    assert hydra_internal_imports(PKG / "configuration" / "hydra_adapter.py")  # the adapter is where they are


def test_the_adapter_rule_sees_every_spelling(tmp_path):
    f = tmp_path / "x.py"
    f.write_text(
        "import hydra._internal.utils\nfrom hydra import _internal\n"
        "def g():\n    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper\n"
    )
    assert hydra_internal_imports(f) == {
        "hydra._internal.utils",
        "hydra._internal",
        "hydra._internal.core_plugins.basic_sweeper",
        "hydra._internal.core_plugins.basic_sweeper.BasicSweeper",
    }


# ---- the layers of docs/architecture.md, bottom first ---------------------------------------------------
LAYERS = (
    ("core", ("uavrl.core", "uavrl.data")),
    ("physics", ("uavrl.physics",)),
    ("problems", ("uavrl.problems",)),
    ("configuration", ("uavrl.configuration",)),
    ("reporting", ("uavrl.reporting",)),
    ("shell", ("uavrl.shell",)),
    ("search", ("uavrl.envs", "uavrl.agents", "uavrl.optimizers", "uavrl.solvers")),
    ("entry points", tuple(f"uavrl.{e}" for e in ENTRY_POINTS)),
)
UPWARD_ALLOWED = {("uavrl.reporting.plots", "uavrl.shell.runs")}
"""Imports across layers the other way, each documented: figures are written through the run folder's
atomic write."""


def layer_of(module: str) -> int | None:
    module = module.removesuffix(MODULE_LEVEL)
    for i, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return None


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for m, deps in sorted(graph.items()):
        here = layer_of(m)
        for d in sorted(deps):
            there = layer_of(d)
            target = d.removesuffix(MODULE_LEVEL)  # a package's __init__ runs on the way to an allowed module
            allowed = any(m == a and (t == target or t.startswith(target + ".")) for a, t in UPWARD_ALLOWED)
            if here is not None and there is not None and there > here and not allowed:
                out.append(f"{m} ({LAYERS[here][0]}) imports {d} ({LAYERS[there][0]})")
    return out


def test_every_module_has_a_layer():
    graph = import_graph(PKG)
    loose = sorted(m for m in graph if layer_of(m) is None and m != "uavrl" and not m.endswith(MODULE_LEVEL))
    assert not loose, f"place in LAYERS (and docs/architecture.md's table): {loose}"


def test_no_module_imports_a_layer_above_its_own():
    bad = upward_imports(import_graph(PKG))
    assert not bad, "\n".join(bad)


def test_the_layer_check_sees_an_upward_import():
    graph = {"uavrl.physics.energy": {"uavrl.shell.app"}, "uavrl.shell.app": {"uavrl.physics.energy"}}
    assert upward_imports(graph) == ["uavrl.physics.energy (physics) imports uavrl.shell.app (shell)"]
