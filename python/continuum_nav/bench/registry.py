"""The one registry of benchmark families: every family module registers its families here.

A family module (:mod:`.families`, :mod:`.hard`, :mod:`.faults`, :mod:`.camera`,
:mod:`.intruders`, :mod:`.independent`) ends with
:func:`register` calls and imports nothing of the other family modules; everything that looks a
family up by name (:func:`generate`, :func:`family_of`, the case ids of :mod:`.case_ids`, the
CLI's ``--family``) asks this module. The package ``continuum_nav.bench`` imports the family
modules before anything can reach this module, so the registry is complete whenever it is used;
:func:`names` lists the families in report order (the chapter's six, the hard ones, the faults
family, the depth camera's, the safety families, the independent ones), whatever the order of
the imports.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["Family", "family", "family_of", "generate", "names", "register", "sized_family"]


@dataclass(frozen=True)
class Family:
    """One registered family.

    Attributes:
        name: the family name (case names are ``f"{name}-{seed}-{i:04d}"``, the faults family's
            ``f"faults-{fault}-{seed}-{i:04d}"``).
        group: one of :data:`GROUPS` (``--family chapter`` / ``hard`` / ``safety`` /
            ``independent`` select one).
        generate: ``generate(n, seed, duration, robot) -> [scenario dict, ...]``; ``duration`` [s]
            is None unless the family accepts an override (``fixed_duration`` is None); ``robot``
            is a ``[robot]`` table to generate for (None: the family's default robot), goals and
            obstacles sized to it (:mod:`continuum_nav.bench.geometry`).
        case: ``case(seed, i) -> scenario dict``, the i-th case alone (what makes a case id
            ``<family>-<seed>-<index>`` replayable); None when the family has no such ids.
        cases: ``cases(n, seed[, robot]) -> [Case, ...]`` with the goal tendon state of each case,
            for families another family builds on (the faults family's bases); None otherwise.
        fixed_duration: why the family sizes its own runs (the error for a ``duration``
            override), or None when ``duration`` may be overridden.
        fixed_robot: why the family keeps its own robot (the error for a ``robot``), or None
            when any robot may be given.
    """

    name: str
    group: str
    generate: Callable[..., list[dict[str, Any]]]
    case: Callable[[int, int], dict[str, Any]] | None = None
    cases: Callable[..., list[Any]] | None = None
    fixed_duration: str | None = None
    fixed_robot: str | None = None


_FAMILIES: dict[str, Family] = {}
#: Report order of the groups; within a group, families keep their registration order.
GROUPS: tuple[str, ...] = ("chapter", "hard", "faults", "camera", "safety", "independent")


def sized_family(name: str, group: str, generate_named: Callable[..., list[dict[str, Any]]],
                 case_named: Callable[[str, int, int], dict[str, Any]], fixed_duration: str,
                 fixed_robot: str | None = None) -> Family:
    """The entry of a family that sizes its own runs, from its module's generators by family name:
    ``generate_named(name, n, seed, robot)`` and ``case_named(name, seed, i)``."""

    def generate_one(n: int, seed: int, _duration: float | None, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
        return generate_named(name, n, seed, robot)

    def case(seed: int, i: int) -> dict[str, Any]:
        return case_named(name, seed, i)

    return Family(name=name, group=group, generate=generate_one, case=case, fixed_duration=fixed_duration, fixed_robot=fixed_robot)


def register(entry: Family) -> None:
    """Adds a family (at import of its module).

    Raises:
        ValueError: a family of that name is registered already.
    """
    if entry.name in _FAMILIES:
        raise ValueError(f"family {entry.name!r} is registered twice")
    if entry.group not in GROUPS:
        raise ValueError(f"family {entry.name!r}: group expected one of {', '.join(GROUPS)}, got {entry.group!r}")
    _FAMILIES[entry.name] = entry


def names(group: str | None = None) -> tuple[str, ...]:
    """The registered family names in report order (:data:`GROUPS`, then registration order), only
    ``group``'s when given."""
    ordered = sorted(_FAMILIES.values(), key=lambda f: GROUPS.index(f.group))  # stable: keeps registration order
    return tuple(f.name for f in ordered if group is None or f.group == group)


def family(name: str) -> Family:
    """The registered family ``name``.

    Raises:
        ValueError: no family of that name (the message lists them).
    """
    try:
        return _FAMILIES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown family {name!r}; expected one of {', '.join(names())}") from None


def generate(family_name: str, n: int, seed: int = 0, *, duration: float | None = None,
             robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``n`` scenario dicts of a family, named ``f"{family}-{seed}-{i:04d}"``.

    Args:
        family_name: one of :func:`names`.
        n: number of cases (>= 0).
        seed: non-negative base seed; case i depends only on (family, seed, i).
        duration: overrides every case's simulated time [s] (quick tests); only the chapter's
            six families accept it (the others size their runs to hold after reaching).
        robot: a ``[robot]`` table (the keys of a scenario file's) to generate the cases for,
            goals and obstacles placed relative to its size; None: the family's default robot.
            Families with ``fixed_robot`` refuse one.

    Returns:
        plain dicts accepted by ``continuum_nav.Scenario.from_dict``.

    Raises:
        ValueError: an unknown family, a negative ``n`` or ``seed``, a ``duration`` or ``robot``
            the family does not accept, or an invalid robot table.
    """
    entry = family(family_name)
    if int(n) < 0:
        raise ValueError(f"n: expected a non-negative number of cases, got {n}")
    if int(seed) < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed}")
    if duration is not None and entry.fixed_duration is not None:
        raise ValueError(f"duration: {entry.fixed_duration}")
    if robot is None:
        return entry.generate(int(n), int(seed), duration)
    if entry.fixed_robot is not None:
        raise ValueError(f"robot: family {family_name!r}: {entry.fixed_robot}")
    return entry.generate(int(n), int(seed), duration, robot)


def family_of(case: dict[str, Any]) -> str:
    """The family of a generated case (from its name), or its name for any other scenario."""
    name = str(case.get("name", ""))
    for f in sorted(names(), key=len, reverse=True):  # longest first: "segments-2" before a shorter prefix
        if name.startswith(f + "-"):
            return f
    return name or "custom"
