"""Reactive navigation: the fields' lemmas, the navigator's contract, the chapter's scenarios."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import continuum_nav as cn

ROBOT = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
vec = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array)


@settings(max_examples=300, deadline=None)
@given(vec, vec.map(lambda v: 0.04 * v), st.floats(0.0, 0.2))
def test_lemma2_and_lemma3(l, r, tol):
    assume(np.linalg.norm(l) > 1e-3 and np.linalg.norm(r) > 1e-5)
    l = l / np.linalg.norm(l)
    f = cn.fields.magnetic_force(r, l, c=1.0, rb=0.05, collinear_tol=tol)
    # Scales by max-abs, not norms: tiny forces would underflow when squared.
    f_scale = np.abs(f).max()
    assert f @ r <= 1e-12 * f_scale * np.abs(r).max()  # Lemma 2: never attracts
    assert abs(l @ f) <= 1e-12 * f_scale  # Lemma 3: no tangential part


@settings(max_examples=100, deadline=None)
@given(vec, st.floats(0.002, 0.039), st.sampled_from([1.0, -1.0]))
def test_collinear_special_case(l, d, sign):
    assume(np.linalg.norm(l) > 1e-3)
    l = l / np.linalg.norm(l)
    r = sign * d * l
    assert np.linalg.norm(cn.fields.magnetic_force(r, l, collinear_tol=0.0)) < 1e-6  # plain: zero
    f = cn.fields.magnetic_force(r, l, collinear_tol=0.02)
    assert np.linalg.norm(f) > 0 and abs(f @ l) < 1e-9 * np.linalg.norm(f)


def test_magnetic_is_the_projection_formula():
    rng = np.random.default_rng(0)
    for _ in range(50):
        l = rng.normal(size=3)
        l /= np.linalg.norm(l)
        r = rng.normal(size=3) * 0.02
        if np.linalg.norm(np.cross(l, r)) / np.linalg.norm(r) < 0.05:
            continue
        rr = np.linalg.norm(r)
        f_expect = -2.0 * ((1 / rr - 1 / 0.04) / rr**2 if rr < 0.04 else 0.0) * (np.eye(3) - np.outer(l, l)) @ r
        np.testing.assert_allclose(cn.fields.magnetic_force(r, l, c=2.0, rb=0.04), f_expect, rtol=1e-12, atol=1e-300)


def test_attraction_alone_moves_the_tip_toward_the_goal():
    goal = np.array([0.05, 0.0, 0.25])
    nav = cn.Navigator(ROBOT, method="magnetic", goal=goal)
    q = np.zeros(9)
    u = nav.command(q)
    v = ROBOT.jacobian(q, 3.0) @ u
    e = ROBOT.tips(q)[-1] - goal
    assert v @ e < 0
    np.testing.assert_allclose(v / np.linalg.norm(v), -e / np.linalg.norm(e), atol=1e-6)


@pytest.mark.parametrize("method", ["electric", "magnetic"])
def test_repulsion_pushes_the_closest_point_away(method):
    q = np.zeros(9)
    nav = cn.Navigator(ROBOT, method=method, goal=ROBOT.tips(q)[-1], barrier_distance=0.0)
    ball = cn.Spheres([[0.035, 0.0, 0.15, 0.015]])
    u, info = nav.command_info(q, ball)
    c = info["contact"]
    exact = 0.035 - 0.015 - 0.012
    if method == "electric":  # the closest point subjected to potentials
        assert c["sigma"] in nav.psp_sigmas.tolist() and exact - 1e-9 <= c["clearance"] < exact + 2e-3
    else:  # the closest point of the continuous backbone
        assert c["clearance"] == pytest.approx(exact, abs=1e-6)
    v = ROBOT.jacobian(q, c["sigma"]) @ u
    assert v[0] < 0  # away from the sphere at +x
    # A point cloud sampled on the same sphere gives the same contact, to the sampling.
    pts = cn.PointCloud(np.array([0.035, 0, 0.15]) + 0.015 * np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    _, info_pc = nav.command_info(q, [pts])
    assert info_pc["contact"]["clearance"] == pytest.approx(c["clearance"], abs=1e-3)


def test_rates_respect_limits():
    lim = ROBOT.tendon_limits
    q = np.array([0.0149, -0.0149, 0.0, 0, 0, 0, 0, 0, 0])
    nav = cn.Navigator(ROBOT, method="electric", goal=(0.2, 0.1, 0.05), dt=0.01)
    u = nav.command(q, cn.Spheres([[0.0, 0.03, 0.2, 0.01]]))
    assert (np.abs(u) <= ROBOT.rate_limits + 1e-15).all()
    q1 = q + 0.01 * u
    assert (q1 >= lim[:, 0] - 1e-15).all() and (q1 <= lim[:, 1] + 1e-15).all()


def test_navigator_errors():
    with pytest.raises(ValueError, match=r"^method: expected one of"):
        cn.Navigator(ROBOT, method="gravity")
    with pytest.raises(ValueError, match=r"unknown field 'gian'"):
        cn.Navigator(ROBOT, gian=1.0)
    nav = cn.Navigator(ROBOT)
    with pytest.raises(ValueError, match=r"^q: expected finite"):
        nav.command(np.full(9, np.nan))
    with pytest.raises(ValueError, match=r"^spheres: expected shape \(K, 4\)"):
        cn.Spheres([[1.0, 2.0]])
    with pytest.raises(ValueError, match=r"radius: expected a positive radius"):
        cn.Spheres([[0, 0, 0, -1.0]])
    with pytest.raises(TypeError, match=r"^obstacles:"):
        nav.command(np.zeros(9), "sphere")
    with pytest.raises(ValueError, match=r"^goal: expected shape \(3,\)"):
        nav.goal = [1.0, 2.0]


PAPER = ["paper-fig11-8", "paper-fig11-9", "paper-fig11-10", "paper-fig11-11"]


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_are_collision_free_and_reach_their_goals(name):
    res = cn.simulate(cn.scenarios.get(name))
    m = res.metrics
    assert not m["collided"] and m["min_clearance"] > 0 and res.clearance.min() > 0
    assert m["reached"] and m["goals_reached"] == m["position_goals"]
    assert m["method"] == cn.scenarios.get(name).method
    # The obstacle really came close: the repulsion had something to do.
    assert m["min_clearance"] < 0.04
    # Same seed, same run.
    again = cn.simulate(cn.scenarios.get(name))
    np.testing.assert_array_equal(res.q_true, again.q_true)


def test_magnetic_extends_less_than_electric():
    """Lemma 3 in practice: on the same scenarios the magnetic method changes segment lengths less."""
    for name in PAPER:
        sc = cn.scenarios.get(name)
        e = cn.simulate(sc, method="electric").metrics
        m = cn.simulate(sc, method="magnetic").metrics
        assert m["max_length_change"] < e["max_length_change"], name


def test_result_shapes_and_unknown_environment():
    sc = cn.scenarios.get("paper-fig11-10")
    res = cn.simulate(sc, seed=3)
    T = sc.n_ticks
    assert res.t.shape == (T,) and res.q_true.shape == (T, 9) and res.measurements.shape == (T, 3, 3)
    assert res.spheres.shape == (T, 1, 4) and res.ready.dtype == bool
    assert res.seed == 3 and res.scenario.seed == 3
    # Navigation waits for the estimator: no command before ready.
    assert np.abs(res.commands[~res.ready]).max() == 0.0
    # Blind robot: with no obstacle range it never sees the sphere, and the run differs.
    d = sc.to_dict()
    d["sensor"]["obstacle_range"] = 0.0
    blind = cn.simulate(cn.Scenario.from_dict(d), seed=3)
    assert blind.metrics["min_clearance"] < res.metrics["min_clearance"]


def approach_speed(q, u, contact):
    n = contact["surface"] - contact["body"]
    n = n / np.linalg.norm(n)
    return float(n @ ROBOT.jacobian(q, contact["sigma"]) @ u)


def test_safety_filter_bounds_the_approach_of_every_obstacle():
    """Goal straight through two spheres: the command may not close in faster than
    barrier_rate * (clearance - margin) on either, and stays within the tendon limits."""
    q = np.zeros(9)
    spheres = [[0.035, 0.0, 0.2, 0.015], [-0.035, 0.0, 0.28, 0.015]]
    nav = cn.Navigator(ROBOT, method="magnetic", goal=(0.2, 0.0, 0.2), barrier_distance=0.02, barrier_margin=0.004, barrier_rate=2.0)
    u = nav.command(q, cn.Spheres(spheres))
    assert (np.abs(u) <= ROBOT.rate_limits + 1e-12).all()
    for s in spheres:
        _, info = nav.command_info(q, cn.Spheres([s]))
        c = info["contact"]
        bound = 2.0 * (c["clearance"] - 0.004)
        assert approach_speed(q, u, c) <= bound + 1e-9
    # Without the filter the same goal drives the body into the first sphere.
    raw = cn.Navigator(ROBOT, method="magnetic", goal=(0.2, 0.0, 0.2), barrier_distance=0.0)
    _, info = raw.command_info(q, cn.Spheres(spheres[:1]))
    assert approach_speed(q, raw.command(q, cn.Spheres(spheres)), info["contact"]) > 2.0 * (info["contact"]["clearance"] - 0.004)


def test_known_obstacle_velocity_makes_the_body_retreat():
    q = np.zeros(9)
    nav = cn.Navigator(ROBOT, method="magnetic", goal=ROBOT.tips(q)[-1])
    ball = [[0.04, 0.0, 0.15, 0.015]]
    still = cn.Spheres(ball)
    coming = cn.Spheres(ball, velocities=[[-0.05, 0.0, 0.0]])
    np.testing.assert_array_equal(coming.velocities, [[-0.05, 0.0, 0.0]])
    _, info = nav.command_info(q, still)
    v_still = approach_speed(q, nav.command(q, still), info["contact"])
    v_coming = approach_speed(q, nav.command(q, coming), info["contact"])
    assert v_coming < v_still and v_coming < 0
    with pytest.raises(ValueError, match=r"^velocities: expected shape \(1, 3\)"):
        cn.Spheres(ball, velocities=[[1.0, 2.0]])


def test_point_cloud_barrier_keeps_clear_of_the_unseen_surface():
    """A sparsely sampled sphere: the filter keeps the true surface clear, not just the samples."""
    d = cn.scenarios.get("paper-fig11-11").to_dict()
    d["navigator"]["profile"] = "project"  # the filter is this project's addition
    d["sensor"]["obstacle_model"] = "points"
    d["sensor"]["points_per_obstacle"] = 24
    res = cn.simulate(cn.Scenario.from_dict(d))
    assert not res.metrics["collided"] and res.metrics["min_clearance"] > 0


@pytest.mark.parametrize("name", cn.scenarios.names())
def test_every_builtin_scenario_is_safe_with_every_method(name):
    sc = cn.scenarios.get(name)
    assert sc.name == name and sc.description
    for method in ("guarded", "electric", "magnetic"):
        m = cn.simulate(sc, method=method).metrics
        assert not m["collided"], (name, method)
        if m["position_goals"] and not (name == "local-minimum" and method == "electric"):
            assert m["reached"], (name, method)  # (electric is stuck there: tests/test_chapter.py)
