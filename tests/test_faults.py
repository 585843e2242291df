"""Issue 14's fault handling from Python: the tracker binding, the estimator's health, safe mode,
the faults family, obstacle memory in the loop, and the README fault table's form."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav.bench import family_of, generate
from continuum_nav.bench.faults import FAULTS, NAMING, generate_faults

ROOT = Path(__file__).resolve().parents[1]


def test_tracker_remembers_extrapolates_inflates_and_forgets():
    tr = cn.SphereTracker(memory=0.05, margin_rate=0.1, smoothing=0.0)
    v = np.array([0.02, 0.0, 0.0])
    for k in range(3):
        s, vel, ages = tr.update([[*(v * 0.01 * k), 0.02]], 0.01)
    assert np.allclose(vel[0], v) and ages[0] == 0.0
    s, vel, ages = tr.update(np.zeros((0, 4)), 0.01)
    assert s.shape == (1, 4) and ages[0] == pytest.approx(0.01)
    assert np.allclose(s[0, :3], v * 0.03) and s[0, 3] == pytest.approx(0.02 + 0.1 * 0.01)
    for _ in range(5):
        s, vel, ages = tr.update(np.zeros((0, 4)), 0.01)
    assert s.shape == (0, 4) and len(tr) == 0
    with pytest.raises(ValueError, match="^memory: expected"):
        cn.SphereTracker(memory=-1.0)
    with pytest.raises(ValueError, match="^keys: expected"):
        tr.update([[0, 0, 0, 0.02]], 0.01, keys=[1, 2])
    with pytest.raises(ValueError, match="^spheres: expected"):
        tr.update([[0, 0, 0]], 0.01)


def test_estimator_health_flags_a_frozen_sensor_and_is_clean_on_live_readings():
    robot = cn.Robot.uniform()
    truth = np.zeros(9)
    tips = np.asarray(robot.tips(truth))
    rng = np.random.default_rng(0)
    live = cn.MultistageEKF(robot, measurement_noise=1e-6)
    frozen = cn.MultistageEKF(robot, measurement_noise=1e-6)
    y0 = tips + rng.normal(0, 1e-3, tips.shape)
    for _ in range(400):
        live.step(np.zeros(9), tips + rng.normal(0, 1e-3, tips.shape))
        frozen.step(np.full(9, 1e-4), y0)  # commanded to move, the reading never changes
    assert live.ready and live.healthy and live.trusted
    assert live.health["counts"] == {f: 0 for f in cn._core.HEALTH_FLAGS}
    assert frozen.health["flags"]["stuck_sensor"] and not frozen.trusted
    frozen.reset_health()
    with pytest.raises(ValueError, match="^health.window: expected"):
        cn.MultistageEKF(robot, health={"window": 0})
    with pytest.raises(ValueError, match="health"):
        cn.MultistageEKF(robot, health={"windw": 10})


def test_safe_mode_holds_still_when_nothing_is_near_and_backs_away_from_a_close_sphere():
    robot = cn.Robot.uniform()
    nav = cn.Navigator(robot)
    q = np.zeros(9)
    u, info = nav.safe_command_info(q, cn.Spheres([[0.2, 0.0, 0.2, 0.01]]))
    assert info["mode"] == "hold" and not u.any()
    close = cn.Spheres([[0.025, 0.0, 0.2, 0.01]], velocities=[[-0.02, 0.0, 0.0]])
    u, info = nav.safe_command_info(q, close)
    assert info["mode"] == "retreat" and u.any()
    before = cn._core.clearance(robot, q, [[0.025, 0.0, 0.2, 0.01]])
    after = cn._core.clearance(robot, q + 0.05 * u, [[0.025, 0.0, 0.2, 0.01]])
    assert after > before
    off = cn.Navigator(robot, safe_mode=False)
    u, info = off.safe_command_info(q, close)
    assert info["mode"] == "hold" and not u.any()
    _, info = nav.command_info(q, close)
    assert info["mode"] == "navigate"


def test_faults_family_is_deterministic_named_and_registered():
    a = generate_faults(3, 0, fault="stuck-tendon")
    assert a == generate_faults(3, 0, fault="stuck-tendon")
    assert [family_of(c) for c in a] == ["faults"] * 3
    assert a[0]["faults"]["stuck_tendon"]["start"] == 0.0
    mixed = generate("faults", len(FAULTS), 0)
    assert [c["name"].split("-0-")[0] for c in mixed] == [f"faults-{f}" for f in FAULTS]
    for c in mixed:
        cn.Scenario.from_dict(c)
    with pytest.raises(ValueError, match="^fault: expected"):
        generate_faults(1, 0, fault="gremlins")
    with pytest.raises(ValueError, match=r"^scenario: faults\.stuck_tendon\.index: expected"):
        cn.Scenario.from_dict({**a[0], "faults": {"stuck_tendon": {"index": 99}}})


def test_missed_detections_collide_without_memory_and_not_with_it():
    case = generate_faults(7, 0, fault="missed-30")[6]
    def run(memory):
        sc = cn.Scenario.from_dict({**case, "tracker": {"memory": memory}})
        return cn.simulate(sc, seed=case["seed"], record=False).metrics
    without, with_memory = run(0.0), run(0.5)
    assert without["collided"], without["min_clearance"]
    assert not with_memory["collided"] and with_memory["min_clearance"] > 0.0


def test_noisy_obstacle_is_cleared_and_its_velocity_bounded_not_read_from_the_noise():
    # 10 mm detection noise: differencing the centres reads ~0.5 m/s of velocity from the noise
    # alone; the tracker's fit reports a small velocity with an uncertainty at most the speed
    # bound, and the run keeps clear.
    case = generate_faults(9, 0, fault="obstacle-noise-10mm")[8]
    m = cn.simulate(cn.Scenario.from_dict(case), seed=case["seed"], record=False).metrics
    assert not m["collided"] and m["min_clearance"] > 0.0
    rng = np.random.default_rng(3)
    tr, raw = cn.SphereTracker(), cn.SphereTracker(noise_sigmas=0.0)
    fitted, differenced = [], []
    for k in range(600):
        c = np.array([[*(rng.normal(0.0, 0.01, 3) + [0.1, 0.0, 0.2]), 0.2]])
        _, v, _ = tr.update(c, 0.01)
        _, v0, _ = raw.update(c, 0.01)
        if k >= 100:
            fitted.append(np.linalg.norm(v[0]))
            differenced.append(np.linalg.norm(v0[0]))
            assert 0.0 <= tr.speed_uncertainty[0] <= tr.config["speed_bound"]
    assert np.mean(differenced) > 0.2 and np.mean(fitted) < 0.2 * np.mean(differenced)


def test_tracker_noise_estimate_from_python():
    rng = np.random.default_rng(2)
    tr = cn.SphereTracker(noise_floor=0.0)
    for _ in range(1500):
        c = rng.normal(0.0, 0.004, 3)
        spheres, vel, _ = tr.update(np.array([[*c, 0.2]]), 0.01)
    assert abs(tr.noise[0] / 0.004 - 1.0) < 0.25
    assert spheres[0, 3] == 0.2 + 3.0 * tr.noise[0]
    assert tr.config["noise_sigmas"] == 3.0 and tr.config["noise_window"] == 50
    with pytest.raises(ValueError, match="noise_window"):
        cn.SphereTracker(noise_window=0)
    with pytest.raises(ValueError, match="noise_sigmas"):
        cn.Scenario.from_dict({"goals": [{"position": [0.05, 0.0, 0.26]}], "tracker": {"noise_sigmas": -1.0}})


def test_recorded_run_has_mode_and_health_arrays():
    sc = cn.Scenario.from_dict({"duration": 1.0, "sensor": {"dropout": 1.0}, "goals": [{"position": [0.05, 0.0, 0.26]}]})
    r = cn.simulate(sc, seed=1)
    mode = np.asarray(r.mode)
    assert mode.shape == (r.n_ticks,) and set(mode.tolist()) == {1}
    assert r.metrics["hold_ticks"] == r.n_ticks and np.asarray(r.healthy).all()


def test_readme_fault_table_is_well_formed():
    sys.path.insert(0, str(ROOT / "benches"))
    import fault_table

    from continuum_nav.bench.blocks import PAGES

    text = (ROOT / PAGES["fault-table"][0]).read_text()
    block = text[text.index(fault_table.BEGIN) : text.index(fault_table.END)]
    assert fault_table.BEGIN not in (ROOT / "README.md").read_text()
    n = int(re.search(r"--n (\d+)", block).group(1))
    rows = [ln for ln in block.splitlines() if ln.startswith("| ") and not ln.startswith("| fault")]
    assert [r.split(" | ")[0][2:] for r in rows] == ["none (fault-free)", *FAULTS]
    for r in rows:
        cells = r.strip("| ").split(" | ")
        for c in (cells[1], cells[2], cells[4]):
            k, m = map(int, c.split("/"))
            assert m == n and 0 <= k <= n, r
        float(cells[3])
        # The faults the monitor must name: k/n; the others: "-".
        if cells[0] in NAMING:
            k, m = map(int, cells[6].split("/"))
            assert m == n and 0 <= k <= n, r
        else:
            assert cells[6] == "-", r
    # The fault-free row: no flag, no collision.
    assert rows[0].split(" | ")[1] == f"0/{n}" and rows[0].split(" | ")[4] == f"0/{n}"
    # A fresh run of the script's row function gives the table's format.
    fresh = fault_table.table([fault_table.run_one(generate_faults(1, 0, fault="none")[0])], ["none"], 1)
    assert fresh.splitlines()[:2] == block.splitlines()[3:5]


def test_lockout_reinitialisation_rescues_the_plain_ekf_from_a_wrong_start():
    """The chapter's failure case of the all-at-once EKF (tests/test_estimation.py) with the gate
    as before (``acquisition="gated"``: gated from the first tick): its gate locks the truth out;
    re-initialising the covariance after a lockout lets it converge. (With the default acquisition
    nothing is gated before convergence, so there is no lockout to rescue: test_estimation.py.)"""
    bent = np.array([-0.006, 0.003, 0.003, 0.002, -0.004, 0.002, 0.003, 0.001, -0.004])  # test_estimation.BENT
    robot = cn.Robot.uniform()
    errs = {}
    for lockout in (20, 100_000):
        ekf = cn.MultistageEKF(robot, measurement_noise=1e-6, all_segments=True, health={"lockout_ticks": lockout}, acquisition="gated")
        rng = np.random.default_rng(7)
        for _ in range(400):
            ekf.step(np.zeros(9), np.asarray(robot.tips(bent)) + rng.normal(0, 1e-3, (3, 3)))
        errs[lockout] = np.linalg.norm(np.asarray(robot.tips(ekf.state)) - np.asarray(robot.tips(bent)), axis=1).max()
        if lockout == 20:
            assert ekf.health["reinits"] > 0
    assert errs[20] < 2e-3 < 10e-3 < errs[100_000], errs
