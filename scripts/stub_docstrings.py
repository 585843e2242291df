"""Copies the compiled module's docstrings (the Rust doc comments of crates/continuum-nav-py) into
its type stub python/continuum_nav/_core.pyi, so that the API docs, which read the stub, show them.

    python scripts/stub_docstrings.py          # rewrite the stub
    python scripts/stub_docstrings.py --check  # exit 1 when the stub's docstrings differ

The Rust doc comments are the one source: a stub docstring of a name that has a runtime docstring
is replaced by it; a name without one (a property the bindings leave undocumented) keeps the
docstring written in the stub. tests/test_api_docs.py runs the check.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
STUB = ROOT / "python" / "continuum_nav" / "_core.pyi"


def runtime_doc(module: Any, qualname: str) -> str | None:
    """The cleaned runtime docstring of ``module.<qualname>`` (a class, function, method or
    property), None when it has none of its own."""
    obj: Any = module
    for part in qualname.split("."):
        obj = inspect.getattr_static(obj, part, None)
        if obj is None:
            return None
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    doc = getattr(obj, "__doc__", None)
    if not isinstance(doc, str) or not doc.strip() or (not inspect.isclass(obj) and doc == type(obj).__doc__):
        return None  # none, or only the descriptor type's own docstring
    return inspect.cleandoc(doc)


def _nodes(tree: ast.Module) -> list[tuple[str, ast.ClassDef | ast.FunctionDef]]:
    """(qualname, node) of every public class, function, method and property getter, in order."""
    out: list[tuple[str, ast.ClassDef | ast.FunctionDef]] = []

    def public(name: str) -> bool:
        return not name.startswith("_") or name == "__new__"

    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and public(node.name):
            out.append((node.name, node))
        elif isinstance(node, ast.ClassDef) and public(node.name):
            out.append((node.name, node))
            for item in node.body:
                if not isinstance(item, ast.FunctionDef) or not public(item.name) or item.name == "__new__":
                    continue
                if any(isinstance(d, ast.Attribute) and d.attr in ("setter", "deleter") for d in item.decorator_list):
                    continue
                out.append((f"{node.name}.{item.name}", item))
    return out


def stub_docs(text: str) -> dict[str, str | None]:
    """qualname -> the stub's docstring (None without one) of every public name of the stub."""
    return {q: ast.get_docstring(n) for q, n in _nodes(ast.parse(text))}


def _literal(doc: str, indent: str) -> list[str]:
    body = doc.replace("\\", "\\\\").replace('"""', '\\"\\"\\"')
    lines = body.split("\n")
    if len(lines) == 1:
        return [f'{indent}"""{lines[0]}"""']
    return [f'{indent}"""{lines[0]}'] + [f"{indent}{ln}" if ln else "" for ln in lines[1:]] + [f'{indent}"""']


def rewrite(text: str, module: Any) -> str:
    """The stub text with every docstring that has a runtime counterpart set to it."""
    lines = text.split("\n")
    edits: list[tuple[int, int, list[str]]] = []  # (first line, end line (exclusive), replacement), 0-based
    for qualname, node in _nodes(ast.parse(text)):
        doc = runtime_doc(module, qualname)
        if doc is None:
            continue
        first = node.body[0]
        indent = " " * (node.col_offset + 4)
        has_doc = isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str)
        if has_doc:
            if ast.get_docstring(node) == doc:
                continue
            edits.append((first.lineno - 1, first.end_lineno or first.lineno, _literal(doc, indent)))
            continue
        # the first line of the body's first statement (its decorators included)
        head_end = min([first.lineno] + [d.lineno for d in getattr(first, "decorator_list", [])]) - 1
        if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and first.value.value is Ellipsis and len(node.body) == 1:
            line = lines[head_end]
            if line.rstrip().endswith(": ..."):  # `def f(...) -> X: ...` on one line: the docstring is the body
                cut = line.rstrip()[: -len(" ...")]
                edits.append((head_end, head_end + 1, [cut, *_literal(doc, indent)]))
                continue
        edits.append((head_end, head_end, _literal(doc, indent)))
    for start, end, new in sorted(edits, reverse=True):
        lines[start:end] = new
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when the stub's docstrings differ from the runtime's")
    a = ap.parse_args(argv)
    from continuum_nav import _core

    text = STUB.read_text(encoding="utf-8")
    new = rewrite(text, _core)
    if a.check:
        if new != text:
            print(f"{STUB.relative_to(ROOT)}: docstrings differ from the compiled module's; run python scripts/stub_docstrings.py", file=sys.stderr)
            return 1
        return 0
    if new != text:
        STUB.write_text(new, encoding="utf-8")
        print(f"wrote {STUB.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
