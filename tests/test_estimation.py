"""The multistage EKF (Algorithm 1) through the Python API."""

import hypothesis.extra.numpy as hnp
import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from hypothesis import given, settings
from hypothesis import strategies as st

import continuum_nav as cn

ROBOT = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
BENT = np.array([-0.006, 0.003, 0.003, 0.002, -0.004, 0.002, 0.003, 0.001, -0.004])


@pytest.mark.parametrize("segments", [3, 5])  # 3: the fixed-size update, 5: the general one
def test_matches_filterpy_with_all_segments_active(segments):
    """Every segment active from step 1, no gate: the same EKF as filterpy's, to ~1e-9."""
    robot = cn.Robot.uniform(segments=segments, length=0.1, tendon_offset=0.01, radius=0.012)
    n3 = 3 * segments
    dt, q_var, r_var, p0 = 0.01, 1e-9, 1e-6, 1e-4
    rng = np.random.default_rng(0)
    ekf = cn.MultistageEKF(robot, dt=dt, process_noise=q_var, measurement_noise=r_var, initial_covariance=p0, all_segments=True, outlier_gate=0.0, clamp=False)
    ref = ExtendedKalmanFilter(dim_x=n3, dim_z=n3, dim_u=n3)
    ref.x = np.zeros((n3, 1))
    ref.P = np.eye(n3) * p0
    ref.Q = np.eye(n3) * q_var
    ref.R = np.eye(n3) * r_var
    ref.F = np.eye(n3)
    ref.B = np.eye(n3) * dt
    q = np.resize(BENT, n3) * 0.5
    tips = np.arange(1.0, segments + 1.0)
    for k in range(300):
        u = 0.004 * np.array([np.sin(0.02 * k + j) for j in range(n3)])
        q = q + dt * u
        y = robot.tips(q) + rng.normal(0, 1e-3, (segments, 3))
        x = ekf.step(u, y)
        ref.predict(u.reshape(n3, 1))
        ref.update(
            y.reshape(n3, 1),
            HJacobian=lambda x: robot.jacobian(x.ravel(), tips).reshape(n3, n3),
            Hx=lambda x: robot.tips(x.ravel()).reshape(n3, 1),
        )
        np.testing.assert_allclose(x, ref.x.ravel(), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ekf.covariance, ref.P, rtol=1e-7, atol=1e-18)


def run_static(ekf, q, steps, rng, noise=1e-3, dropout=None):
    history = []
    for k in range(steps):
        y = ROBOT.tips(q) + rng.normal(0, noise, (3, 3))
        if dropout is not None and dropout(k):
            y[dropout(k) - 1] = np.nan
        ekf.step(np.zeros(9), y)
        history.append(ekf.active_segments)
    return history


def test_multistage_switching():
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, process_noise=1e-10, measurement_noise=1e-6, threshold=2e-3)
    assert ekf.active_segments == 1 and not ekf.ready
    hist = run_static(ekf, BENT, 300, np.random.default_rng(1))
    assert sorted(set(hist)) == [1, 2, 3] and hist == sorted(hist)
    assert ekf.ready and len(ekf.join_steps) == 3
    err = np.linalg.norm(ROBOT.tips(ekf.state) - ROBOT.tips(BENT), axis=1)
    assert err.max() < 1e-3
    P = ekf.covariance
    np.testing.assert_array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0


def test_segment_waits_until_threshold():
    # A threshold the noise can never meet: the second segment never joins.
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6, threshold=1e-6)
    run_static(ekf, BENT, 100, np.random.default_rng(2))
    assert ekf.active_segments == 1 and not ekf.ready


def test_missing_readings_predict_only_and_no_nan():
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6)
    u = np.full(9, 1e-3)
    x = ekf.step(u, np.full((3, 3), np.nan))
    np.testing.assert_allclose(x, 1e-5, rtol=1e-12)
    rng = np.random.default_rng(3)
    run_static(ekf, BENT, 400, rng, dropout=lambda k: 1 + k % 3 if k % 2 else None)
    assert ekf.ready
    assert np.isfinite(ekf.state).all()
    assert np.linalg.norm(ROBOT.tips(ekf.state) - ROBOT.tips(BENT), axis=1).max() < 1.5e-3


def test_the_plain_ekf_failure_was_the_gate():
    """From a straight estimate of a bent robot, with the gate applied from the first tick and no
    lockout recovery (``acquisition="gated"``, the chapter's filter), the all-at-once EKF ends in a
    wrong, limit-bound state while the multistage one converges. The cause is the gate rejecting
    the truth against the unconverged estimate: with the default acquisition (no gate before a tip
    is acquired) both converge."""
    chapter = {"lockout_ticks": 100_000}
    errs = {}
    for acquisition in ("gated", "reacquire"):
        for plain in (True, False):
            ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6, all_segments=plain, health=chapter, acquisition=acquisition)
            run_static(ekf, BENT, 400, np.random.default_rng(7))
            errs[acquisition, plain] = np.linalg.norm(ROBOT.tips(ekf.state) - ROBOT.tips(BENT), axis=1).max()
    assert errs["gated", False] < 1e-3 < 10e-3 < errs["gated", True]
    assert errs["reacquire", False] < 1e-3 and errs["reacquire", True] < 1e-3


#: Random bent poses, tendons within +-14 mm (limits +-15 mm), as in benches/estimator_table.py.
POSES = np.random.default_rng(2024).uniform(-0.014, 0.014, (40, 9))


@pytest.mark.parametrize("plain", [False, True])
def test_acquisition_from_straight_never_locks_itself_out(plain):
    """The issue's defaults (dt 10 ms, measurement noise 1e-6 m^2, 1 mm tip noise), robot still:
    every pose ends within 5 mm and ready. The gate as before fails on some of the same poses."""
    seeds = list(range(len(POSES)))
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6, all_segments=plain)
    r = ekf.trials(POSES, seeds, steps=800)
    assert (r["final_tip_error"] < 5e-3).all(), r["final_tip_error"].max()
    assert r["ready_at_end"].all() and (r["ready_step"] > 0).all() and not r["reinits"].any()
    old = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6, all_segments=plain, acquisition="gated").trials(POSES, seeds, steps=800)
    assert (old["final_tip_error"] > 5e-3).sum() >= 2
    assert ekf.steps == 0  # the trials ran on copies


@settings(max_examples=25, deadline=None)
@given(q=hnp.arrays(np.float64, 9, elements=st.floats(-0.014, 0.014)), seed=st.integers(0, 2**32 - 1), moving=st.booleans())
def test_any_bent_pose_is_acquired_still_or_moving(q, seed, moving):
    amp = 0.003 if moving else 0.0
    center = np.clip(q, -0.014 + amp, 0.014 - amp)
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6)
    r = ekf.trials(center[None], [seed], steps=800, amplitude=amp)
    assert r["final_tip_error"][0] < 5e-3 and r["ready_at_end"][0]


def test_tips_are_gated_only_once_acquired():
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6)
    assert ekf.acquired == [False, False, False]
    assert cn.MultistageEKF(ROBOT, acquisition="gated").acquired == [True, True, True]
    run_static(ekf, BENT, 400, np.random.default_rng(8))
    assert ekf.ready and ekf.acquired == [True, True, True]
    with pytest.raises(ValueError, match="^acquisition: expected"):
        cn.MultistageEKF(ROBOT, acquisition="lax")
    with pytest.raises(ValueError, match="^centers: expected"):
        ekf.trials(np.zeros((2, 9)), [0])
    with pytest.raises(ValueError, match="^center: expected tendon deviations within the limits"):
        ekf.trials(np.full((1, 9), 0.014), [0], amplitude=0.003)
    with pytest.raises(ValueError, match="^period: expected"):
        ekf.trials(np.zeros((1, 9)), [0], period=0.0)


def test_reset_health_drops_a_held_flag_and_it_also_drops_by_itself():
    robot = cn.Robot.uniform()
    tips = np.asarray(robot.tips(np.zeros(9)))
    rng = np.random.default_rng(0)
    y0 = tips + rng.normal(0, 1e-3, tips.shape)
    hold = cn.MultistageEKF(robot, measurement_noise=1e-6).health["config"]["hold_ticks"]

    def frozen():
        ekf = cn.MultistageEKF(robot, measurement_noise=1e-6)
        for _ in range(50):
            ekf.step(np.full(9, 1e-4), y0)  # commanded to move, the reading never changes
        assert ekf.health["flags"]["stuck_sensor"] and not ekf.healthy
        return ekf

    ekf = frozen()
    ekf.reset_health()
    assert not ekf.health["flags"]["stuck_sensor"] and ekf.healthy
    ekf.step(np.zeros(9), tips + rng.normal(0, 1e-3, tips.shape))
    assert not ekf.health["flags"]["stuck_sensor"]
    # Without the reset: the reading lives again, the flag drops after the hold time, not before.
    ekf = frozen()
    raised = []
    for _ in range(hold + 5):
        ekf.step(np.zeros(9), tips + rng.normal(0, 1e-3, tips.shape))
        raised.append(ekf.health["flags"]["stuck_sensor"])
    assert all(raised[: hold - 1]) and not any(raised[hold:])
    with pytest.raises(ValueError, match="hold_ticks"):
        cn.MultistageEKF(robot, health={"hold_ticks": 0})


def test_outliers_rejected():
    """Once acquired (before that nothing is gated: docs/estimation.md), every outlier and only
    the outliers are rejected."""
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6, all_segments=True, x0=BENT)
    rng = np.random.default_rng(4)
    run_static(ekf, BENT, 100, rng)
    assert ekf.ready and ekf.rejected == 0
    for k in range(200):
        y = ROBOT.tips(BENT) + rng.normal(0, 1e-3, (3, 3))
        if k % 7 == 3:
            y[2] += [0.04, -0.03, 0.02]
        ekf.step(np.zeros(9), y)
    assert ekf.rejected == len([k for k in range(200) if k % 7 == 3])
    assert np.linalg.norm(ROBOT.tips(ekf.state)[2] - ROBOT.tips(BENT)[2]) < 1e-3


def test_state_stays_within_limits():
    wide = cn.Robot.uniform(segments=3, tendon_min=-0.04, tendon_max=0.04)
    q_far = np.array([-0.03, 0.015, 0.015, 0, 0, 0, 0, 0, 0])
    ekf = cn.MultistageEKF(ROBOT, dt=0.01, measurement_noise=1e-6)
    rng = np.random.default_rng(5)
    lim = ROBOT.tendon_limits
    for _ in range(100):
        ekf.step(np.zeros(9), wide.tips(q_far) + rng.normal(0, 1e-3, (3, 3)))
        assert (ekf.state >= lim[:, 0]).all() and (ekf.state <= lim[:, 1]).all()


def test_noise_forms_are_equivalent():
    rng = np.random.default_rng(6)
    ys = [ROBOT.tips(BENT) + rng.normal(0, 1e-3, (3, 3)) for _ in range(30)]
    outs = []
    for q, r in [(1e-9, 1e-6), (np.full(9, 1e-9), np.full(9, 1e-6)), (np.eye(9) * 1e-9, np.eye(9) * 1e-6)]:
        ekf = cn.MultistageEKF(ROBOT, dt=0.01, process_noise=q, measurement_noise=r)
        for y in ys:
            ekf.step(np.zeros(9), y)
        outs.append(ekf.state)
    np.testing.assert_array_equal(outs[0], outs[1])
    np.testing.assert_array_equal(outs[0], outs[2])


@pytest.mark.parametrize(
    "args, match",
    [
        ((np.full(9, np.nan), np.zeros((3, 3))), r"^u: expected finite"),
        ((np.zeros(8), np.zeros((3, 3))), r"^u: expected shape \(9,\)"),
        ((np.zeros(9), np.zeros((2, 3))), r"^y: expected shape \(3, 3\)"),
        ((np.zeros(9), np.full((3, 3), np.inf)), r"^y: expected finite readings"),
    ],
)
def test_bad_step_input(args, match):
    ekf = cn.MultistageEKF(ROBOT)
    before = ekf.state.copy()
    with pytest.raises(ValueError, match=match):
        ekf.step(*args)
    np.testing.assert_array_equal(ekf.state, before)
    assert ekf.steps == 0


def test_bad_constructor_input():
    with pytest.raises(ValueError, match=r"^measurement_noise: expected a scalar variance, \(9,\) diagonal or \(9, 9\) matrix"):
        cn.MultistageEKF(ROBOT, measurement_noise=np.ones(4))
    with pytest.raises(ValueError, match=r"^process_noise: expected a positive definite"):
        cn.MultistageEKF(ROBOT, process_noise=-1.0)
    with pytest.raises(ValueError, match=r"^init_state:"):
        cn.MultistageEKF(ROBOT, init_state="mirror")


def test_fig11_7_accuracy():
    """Circle at the tip, 1 mm sensor noise, straight initial estimate of a bent robot."""
    res = cn.simulate(cn.scenarios.get("paper-fig11-7"))
    m = res.metrics
    assert m["tip_rmse"] <= 0.5e-3 and m["backbone_rmse"] <= 1e-3
    assert m["ready_time"] is not None and m["ready_time"] < 2.0
    assert len(m["stage_times"]) == 3 and m["stage_times"] == sorted(m["stage_times"])
    assert res.active_segments[0] == 1 and res.active_segments[-1] == 3
    # The estimate starts straight while the truth is bent: the first end-effector estimate is
    # centimetres off, the converged one sub-millimetre.
    assert np.linalg.norm(res.tips_est[0, 2] - res.tips_true[0, 2]) > 5e-3
    assert np.linalg.norm(res.tips_est[-1, 2] - res.tips_true[-1, 2]) < 1e-3
