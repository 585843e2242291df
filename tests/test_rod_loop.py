"""The closed loop on the quasi-static rod (``[plant] model = "cosserat-static"``) as shipped:
default navigator and estimator, no per-file settings (issue 24; docs/physics.md "The closed
loop on the rod"). Each run takes about a second."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav import simulation
from continuum_nav.bench.registry import generate
from continuum_nav.bench.rod import as_shipped, chapter_cases, rod_row
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


def _case(name: str) -> dict:
    family, seed, i = name.rsplit("-", 2)
    return as_shipped(generate(family, int(i) + 1, int(seed))[int(i)])


def _on(case: dict, plant: str = "cosserat-static", **navigator) -> cn.Scenario:
    d = {**case, "plant": {"model": plant}}
    if navigator:
        d["navigator"] = navigator
    return cn.Scenario.from_dict(d)


# Fault isolation (estimator.health.isolate, on by default) reads the rod's lag behind its
# commands in paper-fig11-10 as a stuck tendon and holds that column: as shipped the goal is
# reached and not held (docs/physics.md); with isolation off it is held.
@pytest.mark.parametrize(("name", "isolate"), [("paper-fig11-9", True), ("paper-fig11-10", False)])
def test_chapter_scenarios_reach_their_goals_on_the_rod(name, isolate):
    (case,) = [c for c in chapter_cases(ROOT) if c["name"] == name]
    if not isolate:
        case = {**case, "estimator": {**case.get("estimator", {}), "health": {"isolate": False}}}
    row = rod_row(case, "cosserat-static")
    assert row["error"] is None, row["error"]
    assert row["goals_reached"] == row["position_goals"] >= 1 and row["held"] and not row["collided"], row
    assert row["tip_rmse"] < 1.5e-3, row["tip_rmse"]
    assert row["plant_us_per_tick"] is not None and row["plant_us_per_tick"] > 0


def test_model_error_keeps_the_estimator_trusted_on_the_rod():
    """static-clutter-0-0001 on the rod: the innovations' persistent mean (the estimate lagging the
    rod) raised biased_sensor on 903 of 1301 ticks before, the loop then in safe mode 70 % of the
    run (healthy on 31 % of the ticks); read as model error (once the estimate has been ready for
    two windows) it scales the process noise and stays trusted half as long again (43 % of the
    ticks against 27 % off, with the defaults of this commit: anti-windup off). Fault isolation is off
    here (on, it names the same lag a stuck tendon in this case: docs/physics.md), and so is the
    slack bound (with it this case no longer reaches its goal: the rod table counts such runs)."""
    case = {**_case("static-clutter-0-0001"), "estimator": {"health": {"isolate": False}}, "navigator": {"slack_band": 0.0}}
    r = simulation.simulate(_on(case), method=None, seed=case["seed"], record=True)
    healthy = np.asarray(r.healthy, dtype=bool).mean()
    assert r.metrics["tip_rmse"] < 1.5e-3
    assert r.metrics["reached"]  # it collides now (min clearance below 0): docs/physics.md, the rod table
    # Off (noise_scale_max = 1): the flag is back and the loop mostly in safe mode.
    off = {**case, "plant": {"model": "cosserat-static"}, "estimator": {"health": {"noise_scale_max": 1.0, "isolate": False}}}
    r0 = simulation.simulate(cn.Scenario.from_dict(off), method=None, seed=case["seed"], record=True)
    healthy_off = np.asarray(r0.healthy, dtype=bool).mean()
    assert healthy_off < 0.4 and healthy > 1.5 * healthy_off, (healthy, healthy_off)


#: The switches of the loop before the measured approach and the early model-error test acted on
#: the rod (docs/physics.md): the barrier rows on the commanded approach until the innovations'
#: adaptation, which waited two windows after readiness; and no slack bound.
OLD = {"navigator": {"measured_approach": "adapted", "slack_band": 0.0}, "estimator": {"health": {"model_error_from": "settled"}}}


def test_the_measured_approach_keeps_the_rod_clear_where_the_commanded_one_did_not():
    """On the rod the body can approach a sphere while the filtered command says it retreats (the
    rod does not move as q += dt u). moving-11-0014: with the rows on the commanded approach (the
    measured one only after the innovations' test has settled) it collides (-3.0 mm); as shipped
    ("auto": the measured approach from the first trusted tick on a plant that is not the model)
    it stays clear (4.2 mm) and reaches and holds its goal. (trap-11-0012 served here until the
    start held still for obstacles whose approach is not sensed: it then stays clear but no longer
    holds its goal; its old run still collides.) The slack bound is off in both runs, to compare
    the approaches alone: as shipped, with it, the run stays clear too but misses its goal."""
    case = {**_case("moving-11-0014"), "navigator": {"slack_band": 0.0}}
    new = rod_row(case, "cosserat-static")
    old = rod_row({**case, **OLD}, "cosserat-static")
    assert old["error"] is None and new["error"] is None
    assert old["collided"] and old["min_clearance"] < -1e-3, old
    assert not new["collided"] and new["success"], new


def _lag(r) -> float:
    """Largest |integral of the commanded rates - estimate| [m] from the first trusted tick."""
    u = np.asarray(r.commands)
    qe = np.asarray(r.q_est)
    trusted = np.asarray(r.ready, dtype=bool) & np.asarray(r.healthy, dtype=bool)
    k0 = int(np.argmax(trusted))
    q = qe[k0] + np.concatenate([np.zeros((1, u.shape[1])), np.cumsum(u[k0:-1] * r.scenario.dt, axis=0)])
    return float(np.abs(q - qe[k0:]).max())


def test_anti_windup_keeps_the_command_near_the_estimate_on_the_rod():
    # Off by default (docs/physics.md): switched on at 1.5 mm here.
    case = _case("moving-0-0004")
    on = simulation.simulate(_on(case, windup_band=1.5e-3), method=None, seed=case["seed"], record=True)
    off = simulation.simulate(_on(case, windup_band=0.0), method=None, seed=case["seed"], record=True)
    assert _lag(on) < 0.8 * _lag(off), (_lag(on), _lag(off))
    assert _lag(on) < 0.015


def test_the_fixes_leave_the_constant_curvature_loop_alone():
    """On the model's own plant the innovations are consistent: no adaptation, no lag beyond the
    band, so switching the three off changes no number."""
    case = _case("trap-0-0002")
    a = simulation.simulate(_on(case, "constant-curvature", windup_band=1.5e-3), method=None, seed=case["seed"], record=True)
    d = {**case, "plant": {"model": "constant-curvature"}, "navigator": {"windup_band": 0.0}, "estimator": {"health": {"noise_scale_max": 1.0}}}
    b = simulation.simulate(cn.Scenario.from_dict(d), method=None, seed=case["seed"], record=True)
    assert np.array_equal(np.asarray(a.q_est), np.asarray(b.q_est))
    assert np.array_equal(np.asarray(a.commands), np.asarray(b.commands))
    assert _lag(a) < 1.5e-3
    # "auto" resolves to the old switches on the model's own plant: the same numbers.
    c = simulation.simulate(cn.Scenario.from_dict({**case, "plant": {"model": "constant-curvature"}, **OLD}), method=None, seed=case["seed"], record=True)
    assert np.array_equal(np.asarray(a.q_est), np.asarray(c.q_est))
    assert np.array_equal(np.asarray(a.commands), np.asarray(c.commands))
    # and "always" acts there too (the estimator's noise in the rows): not the same numbers.
    d = {**case, "plant": {"model": "constant-curvature"}, "navigator": {"measured_approach": "always"}}
    e = simulation.simulate(cn.Scenario.from_dict(d), method=None, seed=case["seed"], record=True)
    assert not np.array_equal(np.asarray(a.commands), np.asarray(e.commands))


def test_the_slack_bound_keeps_the_rod_clear_where_wound_up_slack_made_it_snap():
    """trap-11-0000 on the rod (benches/rod_diagnose.py): with the slack bound off
    (navigator.slack_band = 0) the commands wind up 5-12 mm of slack on three tendons; at 10.35 s
    a slack tendon takes up, the rod jumps (its segment tips 10 mm from the estimate's, the
    clearance falling at 79 mm/s) and the body goes 10.6 mm into the sphere. As shipped (the band
    absent: 0.3 mm on a plant other than the model) no tendon runs slack beyond the band: no
    collision (and the goal was reached and held, before the tip task was fitted to the band).
    Both with the escape planner on, as it was on the rod when this was found; as shipped (the
    planner off on the rod, the task fitted) the case is clear and its goal held."""
    case = _case("trap-11-0000")
    off = rod_row({**case, "navigator": {"slack_band": 0.0, "escape": True}}, "cosserat-static")
    on = rod_row({**case, "navigator": {"escape": True}}, "cosserat-static")
    shipped = rod_row(case, "cosserat-static")
    assert off["error"] is None and on["error"] is None, (off["error"], on["error"])
    assert off["collided"] and off["min_clearance"] < -5e-3, off
    assert not on["collided"] and on["min_clearance"] > 2e-3, on
    assert not shipped["collided"] and shipped["success"], shipped


def test_the_diagnosis_integrates_the_commands_from_the_initial_command_as_the_plant_does():
    """benches/rod_diagnose.py's ``limit`` flag reads the commanded deviations as the plant's
    tendon controllers integrate them. In paper-fig11-11 the initial command leaves tendon 0 slack
    (3 mm commanded, 0.92 mm measured on the rod); started from the measured deviations, the
    integral reached the -15 mm limit and flagged ``limit`` where the plant's command is -13.14 mm
    (benches/rod_reach.py replays the session's commands through the plant and reproduces its
    measured deviations exactly). Sphere and second goal dropped and safe mode off, as in
    docs/physics.md ("paper-fig11-11 on the rod"), cut at 3 s."""
    diagnose = load_script("benches/rod_diagnose.py").diagnose
    (case,) = [c for c in chapter_cases(ROOT) if c["name"] == "paper-fig11-11"]
    free = {**case, "obstacles": [], "goals": case["goals"][:1], "estimator": {"health": {"enabled": False}}, "duration": 3.0}
    row = diagnose(free)
    assert row["error"] is None, row["error"]
    assert abs(row["limit_gap_min"] - 1.86e-3) < 0.05e-3, row["limit_gap_min"]
    assert "limit" not in row["flags"] and "estimate" in row["flags"], row["flags"]


def test_the_actuator_flag_on_the_rod_is_the_stuck_column_latch_on_a_slack_tendon():
    """issue 24 (benches/rod_actuator.py): paper-fig11-11 on the rod as shipped raises the
    estimator's ``actuator`` flag because the health monitor's stuck-column test names tendon 0
    stuck at tick 73, while that tendon takes up its initial slack (2.08 mm): the rod's measured
    deviation moves 0.24 mm of the 2.37 mm commanded. No fault is injected on this plant, so the
    flag is a false alarm; the session's state exposes the flag and the latched columns."""
    trace = load_script("benches/rod_actuator.py").trace
    (case,) = [c for c in chapter_cases(ROOT) if c["name"] == "paper-fig11-11"]
    r = trace({**case, "duration": 1.0})
    (first, *_) = sorted(r["named"], key=lambda e: e["tick"])
    assert (first["tendon"], first["tick"]) == (0, 73), r["named"]
    assert abs(first["slack_start"] - 2.08e-3) < 0.01e-3, first
    assert first["slack_ticks"] > first["window_ticks"] // 2, first
    assert abs(first["measured"]) < 0.2 * abs(first["commanded"]), first
    # Latched from its naming on: the flag is up on every tick after tick 73.
    assert r["actuator_ticks"] == r["ticks"] - 73, r
