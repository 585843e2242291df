"""The repository's scripts (``benches/``, ``scripts/``) loaded as modules for the tests that
check them: one loader, so every test file gets the same module object for a script."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load_script(rel: str) -> ModuleType:
    """The script at ``rel`` (relative to the repository root) as a module, loaded once and kept
    in ``sys.modules`` under its file's stem, the name the scripts import each other by and the
    one a spawned worker imports to unpickle its functions (its folder goes on ``sys.path``)."""
    path = ROOT / rel
    name = path.stem
    if name in sys.modules:
        return sys.modules[name]
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{rel}: not a loadable Python file")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod
