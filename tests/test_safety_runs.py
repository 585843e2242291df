"""The safety guarantee over whole runs (docs/safety.md): a sphere driven into the still body at a
speed within the stated bound (``[tracker] speed_bound``, 50 mm/s), sensed as whole spheres, as
sampled surface points, as noisy spheres (1 mm) and through a depth camera whose unseen side is
bounded (``depth_bound``), never touches the body at any tick of a run
of at least 760 ticks, for cases drawn by hypothesis from seeds no tuning run used (derandomized, so
that CI reruns the same draws). The controls
show the property can fail: without avoidance every case collides, and with the speed bound set
to 0 (a static world asserted) the moving points do."""

from __future__ import annotations

import continuum_nav as cn
import pytest
from continuum_nav.bench.intruders import WITHIN_ASSUMPTIONS, intruder_case
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from _scripts import ROOT, load_script



def _run(case: dict) -> dict:
    return cn.simulate(cn.Scenario.from_dict(case)).metrics


@pytest.mark.parametrize("family", WITHIN_ASSUMPTIONS)
@settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(min_value=10_000, max_value=2**31 - 1))
def test_a_sphere_driven_in_within_the_speed_bound_never_touches_the_body(family: str, seed: int) -> None:
    case = intruder_case(family, seed, 0)
    m = _run(case)
    assert m["ticks"] >= 760
    # Measured stronger than stated: no contact even in the runs where the filter reported rows it
    # could not hold (the guarantee assumes none; benches/safety_table.py counts them).
    assert m["min_clearance"] >= 0.0 and not m["collided"], (case["description"], m["min_clearance"], m["infeasible_ticks"])


def test_without_avoidance_every_intruder_collides() -> None:
    for i in range(4):
        case = intruder_case("intruder-spheres", 7, i)
        case["navigator"] = {"method": "none"}
        assert _run(case)["collided"], case["description"]


def test_a_static_world_asserted_lets_moving_points_collide() -> None:
    """speed_bound = 0: unknown velocities count as 0 and no cloud motion passes the gate, the old
    static-cloud assumption; moving sampled spheres then collide (the settled clearance is
    margin - v / barrier_rate)."""
    hits = 0
    for i in range(6):
        case = intruder_case("intruder-points", 7, i)
        assert not _run(case)["collided"], case["description"]
        case["tracker"] = {"speed_bound": 0.0}
        hits += int(_run(case)["collided"])
    assert hits >= 2, hits


def test_outside_the_retreat_capacity_a_collision_is_flagged_never_silent() -> None:
    """Near the base the body cannot retreat at the speed bound: the runs that collide say so
    (``infeasible_ticks`` > 0: a row that could not be met, or one the body cannot act on)."""
    collided = 0
    for i in range(8):
        m = _run(intruder_case("intruder-base", 7, i))
        if m["collided"]:
            collided += 1
            assert m["infeasible_ticks"] > 0, i
    assert collided >= 1, "the family is meant to leave the assumptions"


def test_retreat_capacity_block_is_current_and_matches_a_finite_difference_jacobian() -> None:
    """docs/safety.md's retreat table is what benches/retreat_capacity.py writes now, and its
    capacity at the tip equals one from a finite-difference Jacobian of the tip position."""
    import numpy as np
    from continuum_nav.bench.blocks import read_block

    mod = load_script("benches/retreat_capacity.py")
    robot = cn.Robot.uniform()
    q = np.zeros(robot.n_tendons)
    cap = mod.capacity(robot, q, np.array([3.0]))[0]
    h = 1e-7
    jac = np.column_stack([(robot.position(q + h * e, 3.0) - robot.position(q - h * e, 3.0)) / (2 * h)
                           for e in np.eye(robot.n_tendons)])
    t = robot.tangent(q, 3.0)
    a = np.cross(t, [1.0, 0.0, 0.0]); a /= np.linalg.norm(a)
    b = np.cross(t, a)
    ang = np.linspace(0.0, 2 * np.pi, mod.DIRECTIONS, endpoint=False)
    n = np.outer(np.cos(ang), a) + np.outer(np.sin(ang), b)
    fd = float(np.min(np.abs(n @ jac) @ np.asarray(robot.rate_limits)))
    assert abs(cap / fd - 1.0) < 1e-5, (cap, fd)
    committed = read_block((ROOT / "docs" / "safety.md").read_text(), mod.BEGIN, mod.END)
    assert "least retreat capacity" in committed and f"{1e3 * cap:.1f} |" in committed


def test_a_cloud_with_two_body_points_inside_the_margin_keeps_both_clear() -> None:
    """Without the escape planner this case has two body points inside one sampled sphere's margin
    that take turns being the minimum; guarding only the minima (before stop 25) let the other one
    chatter in to -0.40 mm, so it fails if the cloud's in-margin samples lose their rows."""
    from continuum_nav.bench import generate

    case = generate("random-clouds", 8, 4242)[7]
    case.setdefault("navigator", {})["escape"] = False
    m = _run(case)
    assert m["min_clearance"] >= 0.0 and not m["collided"], m["min_clearance"]


def test_the_start_holds_still_for_spheres_whose_velocity_is_not_yet_known() -> None:
    """near-base-4242-0081: four still spheres, one 7 mm from the body at the start. Before, the
    start retreated from every sphere whose velocity the tracker did not know yet (its first
    ticks) and drove the body into the sphere beside it (-6.9 mm within 6 ticks). Now the body
    does not move until the estimate is ready, and the run stays clear."""
    import numpy as np
    from continuum_nav import simulation
    from continuum_nav.bench.registry import generate

    case = generate("near-base", 82, 4242)[81]
    r = simulation.simulate(cn.Scenario.from_dict(case), method="guarded", seed=case["seed"], record=True)
    k0 = int(np.argmax(np.asarray(r.ready)))
    q = np.asarray(r.q_true)
    assert k0 > 0 and (np.asarray(r.mode)[:k0] == 1).all(), "held (mode 1) until ready"
    assert np.abs(q[:k0] - q[0]).max() == 0.0
    assert not r.metrics["collided"] and r.metrics["min_clearance"] > 0.0, r
