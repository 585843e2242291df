"""Benchmark case ids: ``<family>-<seed>-<index>`` (e.g. ``head-on-0-0000``) back to the case.

A generated case is named ``f"{family}-{seed}-{i:04d}"`` (:func:`continuum_nav.bench.generate`)
and depends only on (family, seed, i), so its id is enough to rebuild it exactly: the CLI's
``run`` and ``validate`` accept one wherever they take a scenario name.
"""

from __future__ import annotations

import re
from typing import Any, Optional

from . import registry

__all__ = ["case_scenario", "parse_case_id"]

_TAIL = re.compile(r"-(?P<seed>\d+)-(?P<index>\d+)")


def _with_ids() -> tuple[str, ...]:
    """The families whose cases can be rebuilt from their id (every one with a ``case`` function)."""
    return tuple(f for f in registry.names() if registry.family(f).case is not None)


def parse_case_id(spec: str) -> Optional[tuple[str, int, int]]:
    """``"head-on-0-0000"`` -> ``("head-on", 0, 0)``; None when ``spec`` is not the id of a case
    of a known family (any other text, or an unknown family)."""
    spec = spec.strip()
    # by the known names, longest first: a family may hold digits and dashes ("segments-2")
    for family in sorted(_with_ids(), key=len, reverse=True):
        m = _TAIL.fullmatch(spec[len(family):]) if spec.startswith(family) else None
        if m is not None:
            return family, int(m.group("seed")), int(m.group("index"))
    return None


def case_scenario(spec: str) -> dict[str, Any]:
    """The plain scenario dict of the case with id ``spec`` (regenerated, about 10-100 ms).

    Raises:
        ValueError: ``spec`` is not ``<family>-<seed>-<index>`` with a known family.
        GenerationError: the family found no valid case (not expected for ids it generated).
    """
    parsed = parse_case_id(spec)
    if parsed is None:
        raise ValueError(f"{spec!r}: expected a benchmark case id <family>-<seed>-<index> with family one of {', '.join(_with_ids())}")
    family, seed, index = parsed
    case = registry.family(family).case
    assert case is not None  # parse_case_id only knows families with ids
    return case(seed, index)
