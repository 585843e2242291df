"""The guarded navigator's escape planner, its null-space fit at the tendon limits, the
avoidance's rate scaling (default), its yielding to the tip task where the filter turns it into
tip motion (opt-in, for now) and its fade near the goal (opt-in), over whole runs: each
switch, turned off, loses goals the default holds, and none costs a collision.

Cases come from generators at seed 4242, which the committed tables do not use (the chapter and
hard benchmarks use seed 0, the independent table its own, see docs/benchmark.md).
"""

from __future__ import annotations

import copy

import continuum_nav as cn
import pytest
from continuum_nav.bench import generate
from continuum_nav.bench.runner import run_case

SEED = 4242


def _rows(family: str, n: int, **navigator):
    rows = []
    for case in generate(family, n, SEED):
        case = copy.deepcopy(case)
        case.setdefault("navigator", {}).update(navigator)
        rows.append(run_case(case, "guarded"))
    assert all(r["error"] is None for r in rows), [r["error"] for r in rows]
    return rows


def _count(rows, key: str) -> int:
    return sum(bool(r[key]) for r in rows)


def test_the_escape_planner_reaches_goals_the_reactive_field_stalls_short_of() -> None:
    # Point clouds of clutter: the field stalls in front of the sampled surfaces.
    on = _rows("point-cloud", 10)
    off = _rows("point-cloud", 10, escape=False)
    assert _count(on, "collided") == 0 and _count(off, "collided") == 0
    gained = [a["case"] for a, b in zip(on, off) if a["success"] and not b["reached"]]
    lost = [a["case"] for a, b in zip(on, off) if b["success"] and not a["success"]]
    assert len(gained) >= 3, f"escape reached only {gained} beyond the field alone"
    assert not lost, f"escape lost {lost}"


#: The avoidance without the rate scaling (on by default), the fade near the goal and the yielding
#: to the tip task (on by default): the fit's own job. The tests of the fit, the scaling and the
#: fade run without the yielding, which holds most of the goals they compare on by itself.
UNSCALED = {"null_space_rate": 0.0, "null_space_goal_radius": 0.0, "yield_avoidance": False}
#: The rate scaling with the opt-in fade near the goal (docs/navigator.md), without the yielding.
SCALED = {"null_space_rate": 1.0, "null_space_goal_radius": 0.01, "yield_avoidance": False}
#: Without the yielding (on by default).
NO_YIELD = {"yield_avoidance": False}


def test_the_null_space_fit_holds_goals_that_clipping_lets_the_tip_give_up() -> None:
    # Spheres by the first segment of random robots: the unscaled avoidance runs tendons into
    # their limits (scaled first, as SCALED does, the fit seldom binds).
    on = _rows("near-base", 10, **UNSCALED)
    off = _rows("near-base", 10, fit_null_space=False, **UNSCALED)
    assert _count(on, "collided") == 0 and _count(off, "collided") == 0
    assert _count(on, "success") >= _count(off, "success") + 3, (_count(on, "success"), _count(off, "success"))
    lost = [a["case"] for a, b in zip(on, off) if b["success"] and not a["success"]]
    assert not lost, f"the fit lost {lost}"


def test_the_default_rate_scaling_holds_goals_near_the_base() -> None:
    # Near the base the pseudo-inverse asks rates far past the limits: scaled as a whole to the
    # rate box (the default), the avoidance stays a null-space motion and the tip stays put.
    on = _rows("near-base", 30, **NO_YIELD)
    off = _rows("near-base", 30, **UNSCALED)
    assert _count(on, "collided") == 0 and _count(off, "collided") == 0
    assert _count(on, "success") >= _count(off, "success") + 5, (_count(on, "success"), _count(off, "success"))
    lost = [a["case"] for a, b in zip(on, off) if b["success"] and not a["success"]]
    assert not lost, f"the rate scaling lost {lost}"


def test_the_scaled_avoidance_faded_near_the_goal_holds_goals_near_the_base() -> None:
    # Near the base the pseudo-inverse asks rates far past the limits (scaled: the tip stays put),
    # and near the goal the avoidance slides the body into the barrier, which drags the tip off.
    on = _rows("near-base", 30, **SCALED)
    off = _rows("near-base", 30, **UNSCALED)
    assert _count(on, "collided") == 0 and _count(off, "collided") == 0
    assert _count(on, "success") >= _count(off, "success") + 5, (_count(on, "success"), _count(off, "success"))
    lost = [a["case"] for a, b in zip(on, off) if b["success"] and not a["success"]]
    assert not lost, f"scaling and fading lost {lost}"


def test_the_avoidance_gives_way_where_the_filter_turns_it_into_tip_motion() -> None:
    # Spheres by the first segment: the rate-scaled avoidance runs into a barrier row, and the
    # filter's closest command swings the tip off a goal 10 mm away (the escape planner brings it
    # back, the field drives it off again, until the run ends). Yielding holds them.
    on = _rows("near-base", 64)
    off = _rows("near-base", 64, **NO_YIELD)
    assert _count(on, "collided") == 0 and _count(off, "collided") == 0
    assert _count(on, "success") >= _count(off, "success") + 4, (_count(on, "success"), _count(off, "success"))
    lost = [a["case"] for a, b in zip(on, off) if b["success"] and not a["success"]]
    assert not lost, f"yielding lost {lost}"


def test_an_unknown_navigator_switch_value_is_refused() -> None:
    case = generate("point-cloud", 1, SEED)[0]
    case["navigator"]["escape"] = "sometimes"
    with pytest.raises(ValueError, match="escape"):
        cn.Scenario.from_dict(case)
