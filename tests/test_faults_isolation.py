"""Issue 25's fault isolation from Python: a stuck tendon is named `actuator` (not
`biased_sensor`) and held fixed while the robot navigates on, without a collision; the health
report names the stuck column and the excluded sensors; `health.isolate = false` is the behaviour
before (every flag means safe mode)."""

from __future__ import annotations

import numpy as np

import continuum_nav as cn
from continuum_nav import simulation
from continuum_nav.bench.faults import generate_faults, named

def _run(case: dict) -> dict:
    return dict(simulation.simulate(cn.Scenario.from_dict(case), seed=case["seed"], record=False).metrics)


def test_stuck_tendon_runs_never_collide_and_are_named_actuator():
    """16 stuck-tendon cases: no collision, 15 goals at least, and of the runs that raised a flag
    (a stuck tendon the goal hardly needs shows nothing) 90 % at least name it `actuator`
    without `biased_sensor`."""
    flagged = named_runs = reached = 0
    for i, case in enumerate(generate_faults(16, 0, fault="stuck-tendon")):
        m = _run(case)
        flags = [f for f in cn._core.HEALTH_FLAGS if m[f"health_{f}"] > 0]
        assert not m["collided"], (i, m["min_clearance"])
        flagged += bool(flags)
        named_runs += named("stuck-tendon", flags)
        reached += bool(m["reached"])
    assert reached >= 15
    assert flagged >= 8 and named_runs >= 0.9 * flagged, (named_runs, flagged)


def test_the_health_report_names_the_stuck_tendon_and_isolation_can_be_switched_off():
    robot = cn.Robot.uniform()
    rng = np.random.default_rng(3)
    ekf = cn.MultistageEKF(robot, measurement_noise=1e-6)
    truth = np.zeros(9)
    u = np.zeros(9)
    stuck = 4
    for t in range(500):
        ekf.step(u, np.asarray(robot.tips(truth)) + rng.normal(0, 1e-3, (3, 3)))
        held = np.asarray(ekf.health["stuck_tendons"])
        u = np.where(held, 0.0, 4e-3 * np.array([1.0, -0.5, -0.5] * 3) * np.cos(0.01 * t + np.arange(9))) if ekf.ready else np.zeros(9)
        truth += 0.01 * np.where(np.arange(9) == stuck, 0.0, u)
    h = ekf.health
    assert list(np.flatnonzero(h["stuck_tendons"])) == [stuck]
    assert h["flags"]["actuator"] and not h["unhandled"] and ekf.trusted
    assert h["excluded_sensors"] == [False, False, False]
    off = cn.MultistageEKF(robot, measurement_noise=1e-6, health={"isolate": False})
    assert off.health["config"]["isolate"] is False and off.health["stuck_tendons"] == [False] * 9
    ekf.reset_health()
    assert not any(ekf.health["stuck_tendons"])


def test_navigator_set_frozen_holds_the_tendons_and_names_bad_input():
    """`Navigator.set_frozen` from Python: the frozen tendons are commanded exactly 0 while the
    others still move the tip towards the goal; an empty list frees them; bad input is named."""
    robot = cn.Robot.uniform()
    nav = cn.Navigator(robot, goal=[0.03, 0.01, 0.24])
    q = np.zeros(9)
    free = np.asarray(nav.command(q))
    assert np.abs(free).max() > 0
    frozen = [False] * 9
    frozen[int(np.argmax(np.abs(free)))] = True
    nav.set_frozen(frozen)
    assert nav.frozen == frozen
    u = np.asarray(nav.command(q))
    assert u[np.asarray(frozen)].tolist() == [0.0] and np.abs(u).max() > 0
    nav.set_frozen([])
    assert nav.frozen == [False] * 9
    for bad, key in (("abcdefghi", "frozen: expected"), ([True] * 8, "frozen: expected 9 flags")):
        try:
            nav.set_frozen(bad)
        except ValueError as e:
            assert str(e).startswith(key), e
        else:
            raise AssertionError(f"{bad!r} accepted")
