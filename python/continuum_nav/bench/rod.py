"""The rod table's runs (benches/rod_table.py, issue 24): a benchmark case or a chapter scenario
on a chosen plant with the default navigator and estimator, and the row that the table reads.

A case is run as shipped: its ``[navigator]`` and ``[estimator]`` tables are removed (the
defaults: the guarded navigator with safe mode and obstacle memory, the multistage EKF with the
default process noise) and ``[plant] model`` is set to the plant; nothing else changes, so the
same case on ``constant-curvature`` and on ``cosserat-static`` differ only in the plant.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import simulation
from .._core import Scenario

__all__ = ["CHAPTER", "PLANTS", "as_shipped", "chapter_cases", "rod_row"]

#: The plants a row may run on: the estimator's own model, the quasi-static rod (Rust) and the
#: dynamic PyElastica rod (needs the ``physics`` extra).
PLANTS: tuple[str, ...] = ("constant-curvature", "cosserat-static", "cosserat")

#: The chapter's five scenario files (relative to the repository root).
CHAPTER: tuple[str, ...] = tuple(f"scenarios/paper-fig11-{k}.toml" for k in (7, 8, 9, 10, 11))


def as_shipped(case: dict[str, Any]) -> dict[str, Any]:
    """A copy of the scenario dict with the default navigator and estimator (its ``navigator``
    and ``estimator`` tables removed)."""
    out = {k: v for k, v in case.items() if k not in ("navigator", "estimator")}
    return out


def chapter_cases(root: str | Path) -> list[dict[str, Any]]:
    """The chapter's five scenarios (:data:`CHAPTER`) as shipped (:func:`as_shipped`) dicts."""
    cases = []
    for rel in CHAPTER:
        d = Scenario.from_file(Path(root) / rel).to_dict()
        d.pop("plant", None)
        cases.append(as_shipped(d))
    return cases


def _family(name: str) -> str:
    from .registry import family_of

    return "chapter" if name.startswith("paper-") else family_of({"name": name})


def rod_row(case: dict[str, Any], plant: str) -> dict[str, Any]:
    """One run of ``case`` (a dict as :func:`as_shipped` gives it) on ``plant`` (one of
    :data:`PLANTS`); never raises.

    Returns:
        family, case, method (the plant), error (None or "ExceptionType: message"; then nothing
        else), and the Rust metrics' success / reached / held / collided, goals_reached,
        position_goals, min_clearance [m], tip_rmse [m] (the estimator's tip error),
        final_tip_error [m], ticks, plant_us_per_tick [us] (None on the constant-curvature
        plant), us_per_tick [us] (estimator + navigator), rejected_readings, max_tension [N].
    """
    base = {"family": _family(str(case.get("name", ""))), "case": str(case.get("name", "")), "method": plant}
    try:
        if plant not in PLANTS:
            raise ValueError(f"plant: expected one of {', '.join(PLANTS)}, got {plant!r}")
        d = {**case, "plant": {**case.get("plant", {}), "model": plant}}
        sc = Scenario.from_dict(d)
        m: dict[str, Any] = dict(simulation.simulate(sc, method=None, seed=int(d.get("seed", 0)), record=False).metrics)
    except Exception as e:  # noqa: BLE001 - a failing case is a result
        return {**base, "error": f"{type(e).__name__}: {e}"}

    def num(key: str) -> float | None:
        v = m.get(key)
        return None if v is None else float(v)

    return {
        **base,
        "error": None,
        "success": bool(m["success"]),
        "reached": bool(m["reached"]),
        "held": bool(m["held"]),
        "collided": bool(m["collided"]),
        "goals_reached": int(m.get("goals_reached", 0)),
        "position_goals": int(m.get("position_goals", 0)),
        "min_clearance": num("min_clearance"),
        "tip_rmse": num("tip_rmse"),
        "final_tip_error": num("final_tip_error"),
        "ticks": int(m["ticks"]),
        "plant_us_per_tick": num("plant_us_per_tick"),
        "us_per_tick": num("us_per_tick"),
        "rejected_readings": int(m.get("rejected_readings", 0)),
        "max_tension": num("max_tension"),
    }
