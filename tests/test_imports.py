"""No two modules of python/continuum_nav import each other, directly or round a longer circle.

The import graph is read statically with ``ast`` from every module's source, function-level
imports included (a lazy import still ties the two modules together). An edge A -> B means A
names B in an import statement: ``import continuum_nav.x``, ``from continuum_nav import x``
(the submodule x when there is one, else the package, whose ``__init__`` defines the name), and the
relative forms. A package importing its own submodules is an edge like any other; the parent
packages that Python imports implicitly before a submodule are not edges (that is no circle a
module can fall into). Every strongly connected component with more than one module is a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "python" / "continuum_nav"
_EXTENSIONS = (".py", ".pyi", ".so", ".pyd")


def modules(package: Path) -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (source file or None for an extension without a stub, is a package)."""
    out: dict[str, tuple[Path | None, bool]] = {}
    base = package.parent
    for path in sorted(package.rglob("*")):
        if not path.is_file() or "__pycache__" in path.parts:
            continue
        name = path.name.split(".", 1)[0]
        if not any(path.name.endswith(e) for e in _EXTENSIONS):
            continue
        parts = list(path.relative_to(base).parent.parts) + [name]
        is_pkg = name == "__init__"
        if is_pkg:
            parts = parts[:-1]
        dotted = ".".join(parts)
        if path.suffix == ".py":
            out[dotted] = (path, is_pkg)
        else:  # an extension module (or its stub): a node without imports of the package
            out.setdefault(dotted, (None, False))
    return out


def _known(name: str, mods: dict) -> str | None:
    """The module that holds ``name``: itself, or the nearest enclosing module."""
    while name not in mods and "." in name:
        name = name.rsplit(".", 1)[0]
    return name if name in mods else None


def imports_of(module: str, source: str, is_pkg: bool, mods: dict, root: str) -> set[str]:
    """The package's modules that ``module`` (source text) names in any import statement."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # `from pkg import x`: the submodule pkg.x when there is one, else pkg itself
            targets = [f"{target}.{a.name}" if f"{target}.{a.name}" in mods else target for a in node.names]
        for t in targets:
            if t == root or t.startswith(root + "."):
                hit = _known(t, mods)
                if hit is not None and hit != module:
                    found.add(hit)
    return found


def import_graph(package: Path) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports (see the module docstring)."""
    mods = modules(package)
    root = package.name
    graph: dict[str, set[str]] = {}
    for name, (path, is_pkg) in mods.items():
        graph[name] = set() if path is None else imports_of(name, path.read_text(encoding="utf-8"), is_pkg, mods, root)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative), each
    sorted, in sorted order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            advanced = False
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return sorted(out)


def _describe(graph: dict[str, set[str]], comp: list[str]) -> str:
    inside = set(comp)
    edges = "; ".join(f"{a} -> {', '.join(sorted(graph[a] & inside))}" for a in comp)
    return f"{', '.join(comp)} ({edges})"


def test_no_import_cycles_in_the_package():
    graph = import_graph(PACKAGE)
    assert "continuum_nav._core" in graph and "continuum_nav.bench.registry" in graph  # the walk saw the package
    found = cycles(graph)
    assert not found, "import cycles:\n" + "\n".join(_describe(graph, c) for c in found)


# ------------------------------------------------------------------ the checker finds what it must


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root


@pytest.mark.parametrize(
    ("files", "expected"),
    [
        # two modules, one import inside a function
        ({"__init__.py": "", "a.py": "from . import b\n", "b.py": "def f():\n    from .a import x\n"}, [["pkg.a", "pkg.b"]]),
        # three modules round a circle, absolute and relative forms mixed
        (
            {"__init__.py": "", "a.py": "import pkg.b\n", "b.py": "from pkg.sub import c\n", "sub/__init__.py": "", "sub/c.py": "from ..a import y\n"},
            [["pkg.a", "pkg.b", "pkg.sub.c"]],
        ),
        # a submodule reading a name from its package, whose __init__ imports it
        ({"__init__.py": "from .a import f\n", "a.py": "from pkg import g\n"}, [["pkg", "pkg.a"]]),
        # a package importing its submodules, which import each other one way only: no cycle
        ({"__init__.py": "from . import a, b\n", "a.py": "from .b import x\n", "b.py": "import os\n"}, []),
        # an extension module imported from both sides is a leaf, not a circle
        ({"__init__.py": "from . import _ext, a\n", "_ext.pyi": "x: int\n", "a.py": "from ._ext import x\nfrom pkg import _ext\n"}, []),
    ],
)
def test_the_checker_finds_cycles_of_any_length(tmp_path, files, expected):
    assert cycles(import_graph(_package(tmp_path, files))) == expected
