"""Built-in scenarios: the TOML files beside this module, one per figure of the chapter and more.

>>> import continuum_nav as cn
>>> "paper-fig11-10" in cn.scenarios.names()
True
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .._core import Scenario


def _files() -> dict[str, Path]:
    root = Path(str(resources.files(__name__)))
    return {p.stem: p for p in sorted(root.glob("*.toml"))}


def names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return list(_files())


def path(name: str) -> Path:
    """Path of a built-in scenario's TOML file."""
    files = _files()
    if name not in files:
        raise ValueError(f"scenario name: expected one of {', '.join(files)}, got {name!r}")
    return files[name]


def get(name: str) -> Scenario:
    """A built-in scenario by name."""
    return Scenario.from_toml(path(name))


def describe() -> dict[str, str]:
    """Name -> one-line description of every built-in scenario."""
    return {n: get(n).description for n in names()}


__all__ = ["describe", "get", "names", "path"]
