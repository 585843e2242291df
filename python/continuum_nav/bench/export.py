"""``continuum-nav bench --export DIR``: the generated cases as scenario files.

Each case becomes ``DIR/<case name>.toml`` (the name is its id, e.g. ``head-on-0-0000.toml``),
written from the validated scenario (:meth:`continuum_nav.Scenario.to_toml`), so that
``continuum-nav run DIR/head-on-0-0000.toml`` (or ``run head-on-0-0000``) replays it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from .._core import Scenario

__all__ = ["export_cases"]


def export_cases(cases: Sequence[dict[str, Any]], out_dir: str | Path) -> list[Path]:
    """Writes one TOML file per case dict into ``out_dir`` (created) and returns the paths.

    Raises:
        ValueError: a case that is not a valid scenario (the scenario's error, naming the case).
        OSError: the folder or a file cannot be written.
    """
    root = Path(out_dir)
    texts: list[tuple[str, str]] = []
    for case in cases:  # validate all before writing any
        name = str(case.get("name") or f"case-{len(texts):04d}")
        try:
            texts.append((name, Scenario.from_dict(case).to_toml()))
        except ValueError as e:
            raise ValueError(f"case {name}: {e}") from None
    root.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for name, text in texts:
        path = root / f"{name}.toml"
        path.write_text(text)
        paths.append(path)
    return paths
