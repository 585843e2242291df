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


def _rows(fault: str, seed: int, n: int, health: dict | None = None) -> list[dict]:
    from continuum_nav.bench.faults import fault_row

    cases = generate_faults(n, seed, fault=fault)
    if health:
        for c in cases:
            c.setdefault("estimator", {}).setdefault("health", {}).update(health)
    return [fault_row(c) for c in cases]


def test_a_stuck_tendon_is_named_where_it_showed_on_a_fresh_seed():
    """Seed 11 (neither the table's seed 0 nor the tuning seed 5), 24 stuck-tendon cases: no
    collision, and of the runs where the fault showed (`manifested`: a flag raised or the stuck
    column commanded 2 mm at least) 90 % at least name it `actuator` without `biased_sensor`."""
    rows = _rows("stuck-tendon", 11, 24)
    assert all(r["error"] is None and not r["collided"] for r in rows)
    shown = [r for r in rows if r["manifested"]]
    hits = sum(named("stuck-tendon", r["flags"]) for r in shown)
    assert len(shown) >= 18 and hits >= 0.9 * len(shown), (hits, len(shown))


def test_the_actuator_model_removes_the_lag_flags_and_switched_off_they_are_back():
    """Seed 11, 24 actuator-lag cases (first-order actuators, 0.1 s): with the actuator model
    identified online (`health.identify_actuator = true`; off by default) at most 5 runs raise a health
    flag (safe mode) and none collides; switched off, the prediction uses the commanded rates and
    at least twice as many runs raise one (measured: 3 against 14), with no more goals."""
    on = _rows("actuator-lag", 11, 24, {"identify_actuator": True})
    off = _rows("actuator-lag", 11, 24)
    assert all(r["error"] is None for r in on + off)
    flagged_on, flagged_off = sum(bool(r["flags"]) for r in on), sum(bool(r["flags"]) for r in off)
    assert flagged_on <= 5 and flagged_off >= 2 * max(flagged_on, 1), (flagged_on, flagged_off)
    assert not any(r["collided"] for r in on)
    assert sum(r["reached"] for r in on) >= sum(r["reached"] for r in off)
    assert sum(r["retreat_ticks"] for r in on) < sum(r["retreat_ticks"] for r in off)


def test_fault_free_runs_identify_no_actuator_model():
    """Fault-free runs (seed 11, 16 cases): the model is never identified, so the switch changes
    nothing there (the same clearance to the last bit, no flag)."""
    on = _rows("none", 11, 16, {"identify_actuator": True})
    off = _rows("none", 11, 16)
    assert [r["min_clearance"] for r in on] == [r["min_clearance"] for r in off]
    assert not any(r["flags"] for r in on)


def test_the_actuator_switch_is_validated():
    case = generate_faults(1, 11, fault="none")[0]
    case["estimator"] = {"health": {"identify_actuator": "yes"}}
    try:
        cn.Scenario.from_dict(case)
    except ValueError as e:
        assert "estimator.health.identify_actuator: expected a boolean" in str(e), e
    else:
        raise AssertionError("identify_actuator = 'yes' accepted")


def test_the_health_report_gives_the_identified_lag():
    """A first-order actuator (0.1 s) under the EKF: the health report's `actuator_model` gives a
    lag within one grid step of it (0.07-0.14 s) and no cap; the commanded rates alone: None."""
    robot = cn.Robot.uniform()

    def run(tau: float) -> dict:
        rng = np.random.default_rng(8)
        ekf = cn.MultistageEKF(robot, measurement_noise=1e-6, health={"identify_actuator": True})
        truth, applied, u = np.zeros(9), np.zeros(9), np.zeros(9)
        alpha = 1.0 - np.exp(-0.01 / tau) if tau > 0 else 1.0
        for t in range(1500):
            ekf.step(u, np.asarray(robot.tips(truth)) + rng.normal(0, 1e-3, (3, 3)))
            # Rates that change every 0.3 s once ready (sums zero per segment), up to 10 mm/s.
            u = 1e-2 * np.array([1.0, -0.5, -0.5] * 3) * np.sin(1.7 * (t // 30) + np.arange(9)) if ekf.ready else np.zeros(9)
            applied += alpha * (u - applied)
            truth += 0.01 * applied
        return ekf.health

    h = run(0.1)
    assert h["actuator_model"] is not None and 0.07 <= h["actuator_model"]["tau"] <= 0.14, h["actuator_model"]
    assert h["actuator_model"]["cap"] == float("inf")
    assert run(0.0)["actuator_model"] is None


def _biased_ekf_run(bias_tick: int = 300, ticks: int = 420) -> tuple[dict, np.ndarray, np.ndarray]:
    """The default EKF on a robot sweeping its tendons slowly once ready, 1 mm tip noise, the end
    tip sensor 5 mm off along x from `bias_tick` on. Returns the health report, the true and the
    estimated end tip at the end."""
    robot = cn.Robot.uniform()
    rng = np.random.default_rng(12)
    ekf = cn.MultistageEKF(robot, measurement_noise=1e-6)
    truth, u = np.zeros(9), np.zeros(9)
    for t in range(ticks):
        y = np.asarray(robot.tips(truth)) + rng.normal(0, 1e-3, (3, 3))
        if t >= bias_tick:
            y[2, 0] += 5e-3
        ekf.step(u, y)
        u = 3e-3 * np.array([1.0, -0.5, -0.5] * 3) * np.cos(0.01 * t + np.arange(9)) if ekf.ready else np.zeros(9)
        truth += 0.01 * u
    return ekf.health, np.asarray(robot.tips(truth))[2], np.asarray(robot.tips(ekf.state))[2]


def test_a_bias_the_filter_absorbs_is_excluded_within_a_second_and_taken_back():
    """A 5 mm bias on the end tip sensor: the filter (as many states as readings) absorbs most
    of it within a few ticks, so the window's mean innovation stays small; the banks per onset
    tick name the sensor within 1.2 s, it is excluded (the others still fused) and the
    estimate gets back what the bias pulled it off by: the end tip within 2 mm of the truth,
    where the biased reading is 5 mm off."""
    h, true_tip, est_tip = _biased_ekf_run()
    assert h["flags"]["biased_sensor"] and not h["flags"]["actuator"], h["flags"]
    assert h["excluded_sensors"] == [False, False, True], h["excluded_sensors"]
    assert not h["unhandled"]
    assert np.linalg.norm(est_tip - true_tip) < 2e-3, 1e3 * (est_tip - true_tip)


def test_a_biased_sensor_is_named_where_it_showed_on_a_fresh_seed():
    """Seed 11 (neither the table's seed 0 nor the check seed 9191), 24 biased-sensor cases: no
    collision, 22 goals at least, of the runs where the fault showed (`manifested`: a flag
    raised or the run went on 0.5 s after the bias started) 90 % at least name it
    `biased_sensor` without `actuator`, and 20 runs at least of all 24 (measured: 20, all
    where it showed; 17 before the banks per onset tick, the others ending before the window's
    mean innovation flagged)."""
    rows = _rows("biased-sensor", 11, 24)
    assert all(r["error"] is None and not r["collided"] for r in rows)
    assert sum(r["reached"] for r in rows) >= 22
    shown = [r for r in rows if r["manifested"]]
    hits = sum(named("biased-sensor", r["flags"]) for r in shown)
    assert len(shown) >= 18 and hits >= 0.9 * len(shown), (hits, len(shown))
    assert sum(named("biased-sensor", r["flags"]) for r in rows) >= 20


def _moving_plain_ekf(center: np.ndarray, seed: int, steps: int = 1000) -> tuple[dict, float]:
    """The estimator table's moving trial in Python (benches/estimator_table.py): the plain EKF
    (every segment from the first tick) from a straight estimate, the truth swinging every
    tendon by +-3 mm (period 4 s) about `center`, 1 mm tip noise, fault-free. Returns the health
    report and the worst tip error at the end [m]."""
    robot = cn.Robot.uniform()
    ekf = cn.MultistageEKF(robot, dt=0.01, measurement_noise=1e-6, all_segments=True)
    rng = np.random.default_rng(seed)
    phase = 2 * np.pi * np.arange(9) / 9
    prev = center + 3e-3 * np.sin(phase)
    for k in range(steps):
        q = center + 3e-3 * np.sin(2 * np.pi * 0.01 * k / 4.0 + phase)
        ekf.step((q - prev) / 0.01, np.asarray(robot.tips(q)) + rng.normal(0, 1e-3, (3, 3)))
        prev = q
    err = np.linalg.norm(np.asarray(robot.tips(ekf.state)) - np.asarray(robot.tips(prev)), axis=1).max()
    return ekf.health, float(err)


def test_a_plain_ekf_still_converging_on_a_moving_robot_is_no_absorbed_bias():
    """Fault-free moving trials of the plain EKF (the estimator table's first moving poses):
    right after it is ready the filter is still converging, its innovations carry a mean the
    onset banks fit from their earliest onset on. That is no bias starting at an onset: no
    sensor is excluded and nothing is taken back, so the estimate ends within 1 mm of the truth
    (measured: 0.46 and 0.33 mm; the banks without the located-onset test named a bias in both,
    excluded a sensor and ended 3.5 and 3.7 mm off)."""
    centers = np.random.default_rng([0, 1]).uniform(-0.011, 0.011, (250, 9))
    for i in (0, 5):
        h, err = _moving_plain_ekf(centers[i], i)
        assert h["excluded_sensors"] == [False, False, False], (i, h["excluded_sensors"])
        assert err < 1e-3, (i, err)
