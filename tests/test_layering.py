"""The layers import downwards only, through public APIs, with no cycles and no imports
inside functions (a package loads its names lazily through its ``__init__.pyi`` instead).

compiler (graph reasoning) <- hdl (hardware) <- sim.engine (simulation engine) <-
sim.analysis (references, metrics, studies) <- sim.bench (the bench) <- sim (the facade of
the engine and the analysis) <- cellsynth (the command line). A layer reaches into the one
below through its public API, or through that layer's one internal module (``_internal``)
for what a layer above needs and users do not. Each source file is parsed, never imported,
so the test sees exactly what the code says.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parents[1]

# Folder in the checkout -> package name; longest prefix first when ranking.
FOLDERS = {"compiler": "cellsynth.compiler", "hdl": "cellsynth.hdl", "sim": "cellsynth.sim",
           "cli": "cellsynth"}
LAYERS = ["cellsynth.compiler", "cellsynth.hdl", "cellsynth.sim.engine",
          "cellsynth.sim.analysis", "cellsynth.sim.bench", "cellsynth.sim", "cellsynth"]


def layer(module: str) -> str:
    """The layer a module belongs to: the longest layer name that prefixes it."""
    return max((name for name in LAYERS if module == name or module.startswith(name + ".")),
               key=len)


def rank(module: str) -> int:
    return LAYERS.index(layer(module))


def modules() -> dict[str, Path]:
    found = {}
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join([package, *parts])] = path
    return found


MODULES = modules()


def imports(name: str, path: Path) -> list[tuple[str, list[str], int, bool]]:
    """(imported module, names taken from it, line, at module level) for each cellsynth
    import of a module."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    # Module level: the body, and the imports for type checkers only (``if TYPE_CHECKING:``).
    top = {id(node) for node in tree.body} | {
        id(inner) for node in tree.body
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
        for inner in node.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            target, names = node.names[0].name, []
        else:
            continue
        if target == "cellsynth" or target.startswith("cellsynth."):
            found.append((target, names, node.lineno, id(node) in top))
    return found


EDGES = [(name, target, names, line, top) for name, path in MODULES.items()
         for target, names, line, top in imports(name, path)]


def test_every_source_file_is_seen():
    assert {"cellsynth.compiler._maze", "cellsynth.hdl._cell",
            "cellsynth.sim.engine.harness._simulate", "cellsynth.sim.analysis._filter",
            "cellsynth.cli"} <= set(MODULES)


def violations(source: str, edges: list | None = None) -> list[str]:
    """What is wrong with each cellsynth import of module ``source`` among ``edges``
    (default: the checkout's), one line each."""
    found = []
    for _, target, names, line, top in (e for e in edges or EDGES if e[0] == source):
        where = f"{MODULES[source].relative_to(ROOT)}:{line}"
        if not top:
            found.append(f"{where}: imports {target} inside a function (no lazy imports)")
        if layer(source) == layer(target):
            continue   # a layer's own modules
        if rank(target) >= rank(source):
            found.append(f"{where}: {layer(source)} imports up into {target}")
            continue
        # A layer's one internal module (``_internal``) names what the layers above need of
        # it and users do not; every other private module is the layer's own.
        parts = target.split(".")
        if any(p.startswith("_") for p in parts[:-1]) or (
                parts[-1].startswith("_") and parts[-1] != "_internal"):
            found.append(f"{where}: imports the private module {target}")
            continue
        public = getattr(importlib.import_module(target), "__all__", [])
        private = [n for n in names if n not in public and n not in ("engine", "analysis")]
        if private:
            found.append(f"{where}: takes {private} from {target}, not in its __all__")
    return found


@pytest.mark.parametrize("source", sorted(MODULES))
def test_imports_point_down_through_public_apis(source):
    assert violations(source) == []


def test_each_kind_of_violation_is_named():
    source = "cellsynth.sim.analysis._filter"
    edges = [(source, "cellsynth.sim.engine._jit", ["jit"], 3, True),
             (source, "cellsynth.cli", [], 4, True),
             (source, "cellsynth.compiler", ["_maze"], 5, False)]
    assert violations(source, edges) == [
        "sim/analysis/_filter.py:3: imports the private module cellsynth.sim.engine._jit",
        "sim/analysis/_filter.py:4: cellsynth.sim.analysis imports up into cellsynth.cli",
        "sim/analysis/_filter.py:5: imports cellsynth.compiler inside a function (no lazy "
        "imports)",
        "sim/analysis/_filter.py:5: takes ['_maze'] from cellsynth.compiler, not in its "
        "__all__"]


def test_no_import_cycles():
    graph = nx.DiGraph()
    graph.add_nodes_from(MODULES)
    for source, target, names, _, _ in EDGES:
        # "from .pkg import name" may name a submodule; otherwise it is the package itself.
        for n in names:
            if f"{target}.{n}" in MODULES:
                graph.add_edge(source, f"{target}.{n}")
        if target in MODULES and target != source:
            graph.add_edge(source, target)
    # A package's __init__ imports its own modules; that is the one edge type allowed both
    # ways (a module importing its package's public names would close a loop through it).
    cycles = list(nx.simple_cycles(graph))
    assert cycles == [], f"import cycles: {cycles[:3]}"


def test_every_package_is_installed():
    # pyproject.toml lists the packages by name (the folders map to cellsynth.*): a new
    # subpackage missing there imports in a checkout and fails in an installed copy.
    import tomllib
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    packages = {name for name, path in MODULES.items() if path.name == "__init__.py"}
    assert packages - listed == set()
