"""The package's import graph, read from the source with ``ast``: no cycle between
modules, no import against the layer order of docs/architecture.md ("Layers"), and
no module named in a string (a dependency the graph cannot see).

Every import counts: at module level, inside a function, and under ``if
TYPE_CHECKING:`` (an import for annotations only is still an arrow a reader
follows). ``from P import name`` depends on the module ``P.name`` where that is a
module, else on ``P``.
"""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_NAME = "wbimp_drake"
ARCHITECTURE = ROOT / "docs" / "architecture.md"
# Calls that import a module by a name computed at run time.
DYNAMIC_IMPORTS = {"import_module", "__import__", "find_spec", "run_module", "import_string"}


def package_modules(package_dir):
    """{dotted name: (path, is a package)} of every module under ``package_dir``."""
    modules = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(package_dir.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return modules


def _module_of(name, modules):
    """The longest prefix of the dotted ``name`` that is one of ``modules``."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _docstrings(tree):
    nodes = [tree] + [n for n in ast.walk(tree)
                      if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
    return {id(n.body[0].value) for n in nodes if n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}


def read_graph(modules, package):
    """(edges, named): edges {module: {imported module: first line}} inside the
    package, and named [(module, line, what)] for modules named in strings or
    imported by a computed name."""
    edges, named = {}, []
    for module, (path, is_package) in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        here = module if is_package else module.rpartition(".")[0]
        found = edges.setdefault(module, {})
        docstrings = _docstrings(tree)
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = here.split(".")[: len(here.split(".")) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                # "from package import submodule" runs the package's __init__ too.
                targets = [base] + [f"{base}.{alias.name}" for alias in node.names
                                    if f"{base}.{alias.name}" in modules]
            elif isinstance(node, ast.Call):
                function = node.func
                name = getattr(function, "attr", None) or getattr(function, "id", None)
                if name in DYNAMIC_IMPORTS:
                    named.append((module, node.lineno, f"{name}(...)"))
            elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
                  and id(node) not in docstrings and node.value in modules
                  and node.value.startswith(package + ".")):
                named.append((module, node.lineno, repr(node.value)))
            for target in targets:
                if target == package or target.startswith(package + "."):
                    imported = _module_of(target, modules)
                    if imported and imported != module:
                        found.setdefault(imported, node.lineno)
    return edges, named


def cycles(edges):
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def documented_layers(text):
    """The layers in order, lowest first, from the line ``Layers: `a` < `b` < ...``."""
    match = re.search(r"^Layers, lowest first: (.+)$", text, re.MULTILINE)
    assert match, "docs/architecture.md has no 'Layers, lowest first:' line"
    return [name.strip().strip("`") for name in match.group(1).rstrip(".").split("<")]


def layer_of(module, package):
    """The first folder (or top-level module) under the package; the package's own
    ``__init__`` and ``__main__`` are the package itself."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1] == "__main__":
        return package
    return parts[1]


def upward_imports(edges, layers, package):
    """[(module, line, imported)] of imports from a layer to a higher one, and of
    modules in no documented layer."""
    rank = {layer: i for i, layer in enumerate(layers)}
    found = []
    for module, imported in sorted(edges.items()):
        if layer_of(module, package) not in rank:
            found.append((module, 0, "(in no documented layer)"))
            continue
        for target, line in sorted(imported.items()):
            if rank.get(layer_of(target, package), len(rank)) > rank[layer_of(module, package)]:
                found.append((module, line, target))
    return found


@pytest.fixture(scope="module")
def graph():
    modules = package_modules(ROOT / PACKAGE_NAME)
    return modules, *read_graph(modules, PACKAGE_NAME)


def test_no_module_imports_itself_back(graph):
    _, edges, _ = graph
    found = cycles(edges)
    described = []
    for component in found:
        members = set(component)
        arrows = [f"{m}:{edges[m][t]} -> {t}" for m in component for t in edges[m] if t in members]
        described.append("; ".join(arrows))
    assert found == [], "import cycles: " + " | ".join(described)


def test_no_import_runs_against_the_layer_order(graph):
    _, edges, _ = graph
    layers = documented_layers(ARCHITECTURE.read_text())
    assert layers[0] == "common" and layers[-1] == PACKAGE_NAME
    found = upward_imports(edges, layers, PACKAGE_NAME)
    assert found == [], "imports against " + " < ".join(layers) + ": " + ", ".join(
        f"{module}:{line} -> {target}" for module, line, target in found)


def test_no_module_is_named_in_a_string(graph):
    _, _, named = graph
    assert named == [], "modules named in strings or imported by a computed name: " + ", ".join(
        f"{module}:{line} {what}" for module, line, what in named)


def test_the_graph_holds_the_imports_of_every_kind(graph):
    modules, edges, _ = graph
    assert len(modules) > 100
    # A module-level import, one inside a function and one of a submodule by `from P import m`.
    assert "wbimp_drake.common.errors" in edges["wbimp_drake.cli"]
    assert "wbimp_drake.studies.tune" in edges["wbimp_drake.cli"]
    assert "wbimp_drake.studies.reproduce.claims" in edges["wbimp_drake.studies.reproduce.maps"]


TOY = {
    "toy/__init__.py": "",
    "toy/low/__init__.py": "",
    "toy/low/a.py": "import toy.low.b\n",
    "toy/low/b.py": "def f():\n    from toy.low import a\n",  # a cycle, inside a function
    "toy/high/__init__.py": "",
    "toy/high/c.py": '"""Mentions toy.low.a in its docstring, which is fine."""\nfrom ..low import b\n',
    "toy/low/d.py": "from toy.high.c import x\nNAMES = ('toy.high.c',)\n",
    "toy/low/e.py": "import importlib\nimportlib.import_module(NAME)\n",
    # An import for annotations only is an arrow too: here an upward one.
    "toy/low/f.py": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                     "    from toy.high.c import y\n"),
}


def test_the_checks_find_a_cycle_an_upward_import_and_a_named_module(tmp_path):
    for name, text in TOY.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    modules = package_modules(tmp_path / "toy")
    edges, named = read_graph(modules, "toy")
    assert cycles(edges) == [["toy.low.a", "toy.low.b"]]
    # A relative import, resolved: the package's __init__ runs too.
    assert edges["toy.high.c"] == {"toy.low": 2, "toy.low.b": 2}
    layers = documented_layers("Layers, lowest first: `low` < `high` < `toy`.\n")
    assert upward_imports(edges, layers, "toy") == [
        ("toy.low.d", 1, "toy.high.c"), ("toy.low.f", 3, "toy.high.c")]
    assert named == [("toy.low.d", 2, "'toy.high.c'"), ("toy.low.e", 2, "import_module(...)")]
