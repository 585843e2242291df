"""``continuum-nav bench --cases DIR``: scenario files as benchmark cases.

Every ``*.toml`` and ``*.json`` file directly in the folder is one case (files written by ``bench
--export``, or the user's own scenarios), read and validated like ``continuum-nav run FILE`` and
run as the plain scenario dict :meth:`continuum_nav.Scenario.to_dict` gives. A case keeps its
scenario ``name``: exported cases (``<family>-<seed>-<index>``) are grouped by their family in the
tables, any other scenario is a row of its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .._core import Scenario

__all__ = ["SUFFIXES", "load_cases"]

#: The file kinds read as cases.
SUFFIXES: tuple[str, ...] = (".toml", ".json")


def load_cases(folder: str | Path) -> list[dict[str, Any]]:
    """The scenario dicts of the files in ``folder``, in file-name order.

    Raises:
        ValueError: the folder is missing or holds no scenario file; a file is not a valid
            scenario (its message names the file and the key); two files have the same scenario
            name (a case is known by its name in the tables and the journal).
    """
    root = Path(folder)
    if not root.is_dir():
        raise ValueError(f"{root}: expected a folder of scenario files (.toml or .json)")
    files = sorted(p for p in root.iterdir() if p.is_file() and p.suffix.lower() in SUFFIXES)
    if not files:
        raise ValueError(f"{root}: no scenario files (.toml or .json) in the folder")
    cases: list[dict[str, Any]] = []
    seen: dict[str, Path] = {}
    for path in files:
        try:
            case = Scenario.from_file(str(path)).to_dict()
        except (OSError, ValueError) as e:
            message = str(e)
            raise ValueError(message if str(path) in message else f"{path}: {message}") from None
        name = str(case.get("name") or path.stem)
        case["name"] = name
        if name in seen:
            raise ValueError(f"{path}: scenario name {name!r} is also the name of {seen[name]} (cases need distinct names)")
        seen[name] = path
        cases.append(case)
    return cases
