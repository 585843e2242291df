"""The cases of scripts/fuzz.py: hostile argument generators, one call per public entry point of
continuum_nav (``ENTRY_POINTS``), mutations of the built-in scenario files, and the check of one
call's outcome. Every generator takes a ``random.Random`` (tests/test_fuzz.py passes hypothesis's
``randoms()``)."""

from __future__ import annotations

import json
import math
import os
import random
import re
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fuzz_mutations import _BUILTIN, _BUILTIN_TEXT, SHORT, _load_builtin, mutate, mutate_toml, names_key_path, run_scenario, shortened

ROOT = Path(__file__).resolve().parents[1]
OUTCOMES = ["ok-finite", "ValueError", "TypeError", "other-exception", "non-finite-output", "crash", "hang"]
FINE = {"ok-finite", "ValueError", "TypeError"}

# ---------------------------------------------------------------------------------------------
# Values

REALS = [0.0, -0.0, 1.0, -1.0, 0.5, 0.01, -0.01, 0.1, 3.0, 1e-3, 1e-6, 1e-9, 5e-324, -5e-324, 2.2e-308,
         1e6, -1e6, 1e9, 1e300, -1e300, 1.7976931348623157e308, float("inf"), float("-inf"), float("nan")]
ODD = [True, False, 1j, 0.1 + 0.2j, "0.1", "abc", None, [], [0.1], {}, b"1", object(), np.bool_(True),
       np.float32(0.1), np.int64(3), np.complex128(1j), 2**64, -(2**64), 10**400, -(10**400), 3]


def real(rng: random.Random) -> Any:
    """A float argument: usually sensible, often extreme, sometimes of the wrong type."""
    r = rng.random()
    if r < 0.35:
        return rng.uniform(-0.05, 0.15)
    if r < 0.8:
        return rng.choice(REALS)
    return rng.choice(ODD)


def positive(rng: random.Random, typical: float) -> Any:
    """A positive scale near `typical`, or anything `real` gives."""
    return typical * rng.uniform(0.2, 3.0) if rng.random() < 0.6 else real(rng)


def count(rng: random.Random, typical: int) -> Any:
    r = rng.random()
    if r < 0.6:
        return rng.randint(max(0, typical - 3), typical + 3)
    return rng.choice([0, -1, -2, 1, 10**3, 10**5, 10**9, 10**11, 2**63, 2**64, -(2**64), 10**40, True, False, 3.0, 2.5,
                       "3", None, np.int64(2), np.uint8(4), float("nan")])


def floats(rng: random.Random, shape: tuple[int, ...], scale: float = 0.01) -> Any:
    """An array-like of `shape`, usually sensible values; sometimes poisoned or mis-shaped, or
    not an array of reals at all (complex, bool, masked, strings, ragged lists)."""
    r = rng.random()
    a = np.array([rng.uniform(-scale, scale) for _ in range(int(np.prod(shape)))], dtype=np.float64).reshape(shape)
    if r < 0.55:
        return a if rng.random() < 0.7 else a.tolist()
    if r < 0.75 and a.size:
        a.flat[rng.randrange(a.size)] = rng.choice(REALS)
        return a
    if r < 0.85:
        bad = list(shape) or [1]
        bad[rng.randrange(len(bad))] += rng.choice([-1, 1, 2])
        return np.zeros([max(0, b) for b in bad])
    return rng.choice([
        a.astype(np.complex128) + 1j * scale, a > 0, np.ma.masked_array(a, mask=np.ones(a.shape, bool)), a.astype(np.float32),
        a.astype(str), [[1, 2], [3]], "abc", None, 0.1, a.T, a[::-1], np.asfortranarray(a) if a.ndim > 1 else a,
        np.full(shape, np.nan), np.full(shape, 1e300), np.zeros(shape, dtype=np.int64), [True] * max(1, a.size), {},
    ])


# ---------------------------------------------------------------------------------------------
# Robots, states, obstacles

def _robots() -> list[Any]:
    import continuum_nav as cn

    return [cn.Robot.uniform(), cn.Robot.uniform(segments=1), cn.Robot.uniform(segments=2, length=0.05, tendon_offset=0.004, radius=0.006),
            cn.Robot([dict(length=0.1, tendon_offset=0.01, radius=0.012), dict(length=0.08, tendon_offset=0.008, radius=0.01, tendon_min=-0.01, tendon_max=0.01)])]


_ROBOTS: list[Any] = []


def robot(rng: random.Random) -> Any:
    if not _ROBOTS:
        _ROBOTS.extend(_robots())
    return rng.choice(_ROBOTS)


def state(rng: random.Random, r: Any) -> Any:
    """A tendon state of robot `r`: within its limits most of the time."""
    if rng.random() < 0.6:
        lim = r.tendon_limits
        return np.array([rng.uniform(lo, hi) for lo, hi in lim])
    return floats(rng, (r.n_tendons,), scale=0.05)


def sigma(rng: random.Random, r: Any) -> Any:
    x = rng.random()
    if x < 0.5:
        return rng.uniform(0, r.n_segments)
    if x < 0.7:
        return np.array([rng.uniform(0, r.n_segments) for _ in range(rng.randint(0, 5))])
    return rng.choice([-0.1, r.n_segments + 0.1, float("nan"), float("inf"), True, 1j, "1", None, np.array([[0.5]]), [0.5, float("nan")], 2**64])


def spheres_array(rng: random.Random) -> Any:
    k = rng.randint(0, 4)
    rows = [[rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0, 0.35), rng.uniform(0.002, 0.03)] for _ in range(k)]
    a = np.array(rows, dtype=np.float64).reshape(k, 4)
    return a if rng.random() < 0.6 else floats(rng, (k, 4), 0.1) if k else rng.choice([a, np.zeros(0), np.zeros((0, 4)), [[0, 0, 0.1, -1]], [[0, 0, 0.1, 0]]])


def obstacles(rng: random.Random) -> Any:
    import continuum_nav as cn

    r = rng.random()
    try:
        if r < 0.3:
            return None
        if r < 0.65:
            return cn.Spheres(spheres_array(rng), None if rng.random() < 0.6 else floats(rng, (1, 3), 0.05))
        if r < 0.85:
            m = rng.randint(0, 6)
            return cn.PointCloud(np.array([[rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0, 0.35)] for _ in range(m)]).reshape(m, 3))
    except (ValueError, TypeError):
        return None
    return rng.choice([[], "spheres", 3, [None], [cn.PointCloud(np.zeros((0, 3)))], object()])


# ---------------------------------------------------------------------------------------------
# Entry points: each draws its arguments from rng and makes one call

def _uniform_kwargs(rng: random.Random) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    if rng.random() < 0.5:
        kw["segments"] = count(rng, 3)
    for k, typ in [("length", 0.1), ("tendon_offset", 0.01), ("radius", 0.012)]:
        if rng.random() < 0.4:
            kw[k] = positive(rng, typ)
    for k in ["tendon_min", "tendon_max", "rate_max"]:
        if rng.random() < 0.15:
            kw[k] = real(rng)
    return kw


def ep_robot_uniform(rng):
    import continuum_nav as cn

    return cn.Robot.uniform(**_uniform_kwargs(rng))


def ep_robot_new(rng):
    import continuum_nav as cn

    segs = [{k: positive(rng, t) for k, t in [("length", 0.1), ("tendon_offset", 0.01), ("radius", 0.01)] if rng.random() < 0.9} for _ in range(rng.randint(0, 4))]
    if segs and rng.random() < 0.3:
        segs[0][rng.choice(["tendon_min", "tendon_max", "rate_max", "colour"])] = real(rng)
    return cn.Robot(rng.choice([segs, segs, segs, tuple(segs), 3, "segments", [3], iter(segs)]))


def _robot_method(name: str, args: Callable[[random.Random, Any], tuple]) -> Callable:
    def call(rng):
        r = robot(rng)
        return getattr(r, name)(*args(rng, r))

    call.__name__ = f"ep_robot_{name}"
    return call


ROBOT_METHODS = {
    "Robot.config": _robot_method("config", lambda rng, r: (state(rng, r),)),
    "Robot.tendons": _robot_method("tendons", lambda rng, r: (floats(rng, (r.n_segments, 3), 1.0) if rng.random() < 0.5 else r.config(r.tendon_limits.mean(axis=1)),)),
    "Robot.position": _robot_method("position", lambda rng, r: (state(rng, r), sigma(rng, r))),
    "Robot.tangent": _robot_method("tangent", lambda rng, r: (state(rng, r), sigma(rng, r))),
    "Robot.pose": _robot_method("pose", lambda rng, r: (state(rng, r), sigma(rng, r))),
    "Robot.jacobian": _robot_method("jacobian", lambda rng, r: (state(rng, r), sigma(rng, r))),
    "Robot.pose_jacobian": _robot_method("pose_jacobian", lambda rng, r: (state(rng, r), sigma(rng, r))),
    "Robot.tips": _robot_method("tips", lambda rng, r: (state(rng, r) if rng.random() < 0.7 else floats(rng, (rng.randint(0, 3), r.n_tendons), 0.05),)),
    "Robot.backbone_sigmas": _robot_method("backbone_sigmas", lambda rng, r: (count(rng, 10),)),
    "Robot.backbone": _robot_method("backbone", lambda rng, r: (state(rng, r), count(rng, 5))),
    "Robot.arc_lengths": _robot_method("arc_lengths", lambda rng, r: (state(rng, r),)),
}


def _ekf(rng, r):
    import continuum_nav as cn

    kw: dict[str, Any] = {}
    for k, t in [("process_noise", 1e-10), ("measurement_noise", 1e-6), ("threshold", 2e-3), ("initial_covariance", 1e-4), ("outlier_gate", 30.0), ("error_smoothing", 0.9)]:
        if rng.random() < 0.15:
            kw[k] = positive(rng, t) if rng.random() < 0.8 else floats(rng, (r.n_tendons,), t)
    if rng.random() < 0.1:
        kw["init_state"] = rng.choice(["arc", "straight", "bent", 3])
    for k in ["all_segments", "clamp"]:
        if rng.random() < 0.15:
            kw[k] = rng.choice([True, False, 1, None])
    if rng.random() < 0.15:
        kw["x0"] = state(rng, r)
    dt = positive(rng, 0.01) if rng.random() < 0.2 else 0.01
    return cn.MultistageEKF(r, dt, **kw)


def ep_ekf_new(rng):
    return _ekf(rng, robot(rng))


def ep_ekf_step(rng):
    r = robot(rng)
    f = _ekf(rng, r)
    q = r.tendon_limits.mean(axis=1)
    out = None
    for _ in range(rng.randint(1, 6)):
        u = floats(rng, (r.n_tendons,), 0.02) if rng.random() < 0.3 else np.zeros(r.n_tendons)
        y = r.tips(q) + np.array([[rng.gauss(0, 1e-3) for _ in range(3)] for _ in range(r.n_segments)])
        if rng.random() < 0.3:
            y = floats(rng, (r.n_segments, 3), 0.3)
        out = f.step(u, y)
    return out, f.covariance, f.error if math.isfinite(f.error) else 0.0


def ep_ekf_state(rng):
    r = robot(rng)
    f = _ekf(rng, r)
    f.state = state(rng, r)
    return f.state


def _navigator(rng, r):
    import continuum_nav as cn

    gains: dict[str, Any] = {}
    for k, t in [("gain", 3.0), ("max_tip_speed", 0.08), ("eta", 2e-6), ("rho0", 0.04), ("c", 2e-6), ("rb", 0.04), ("max_repulsive_speed", 0.05),
                 ("collinear_tol", 0.02), ("damping", 0.002), ("barrier_distance", 0.02), ("barrier_margin", 0.004), ("barrier_rate", 2.0)]:
        if rng.random() < 0.06:
            gains[k] = positive(rng, t)
    if rng.random() < 0.05:
        gains["psp_per_segment"] = count(rng, 5)
    for k, vals in [("priority", ["sum", "nullspace", "max"]), ("profile", ["project", "published", 1]), ("contact_points", ["chapter", "backbone", "psp", ""]),
                    ("feedforward", [True, False, 1.0])]:
        if rng.random() < 0.05:
            gains[k] = rng.choice(vals)
    if rng.random() < 0.03:
        gains[rng.choice(["gian", "method", "dt"])] = 1.0
    method = rng.choice([None, "guarded", "electric", "magnetic", "none", None, "magnet", 3])
    goal = None if rng.random() < 0.2 else floats(rng, (3,), 0.2) if rng.random() < 0.3 else np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.1, 0.3)])
    dt = 0.01 if rng.random() < 0.8 else positive(rng, 0.01)
    return cn.Navigator(r, method, goal, dt, **gains)


def ep_navigator_new(rng):
    n = _navigator(rng, robot(rng))
    return n.goal, n.psp_sigmas


def ep_navigator_command(rng):
    r = robot(rng)
    n = _navigator(rng, r)
    if rng.random() < 0.15:
        n.goal_velocity = floats(rng, (3,), 0.05)
    out = None
    for _ in range(rng.randint(1, 3)):
        u, info = n.command_info(state(rng, r), obstacles(rng))
        out = (u, info["v_goal"], info["v_obs"], info["contact"]["clearance"] if info["contact"] else 0.0)
    return out


def ep_navigator_goal(rng):
    r = robot(rng)
    n = _navigator(rng, r)
    n.goal = floats(rng, (3,), 0.3)
    return n.command(state(rng, r))


def ep_navigator_safe(rng):
    r = robot(rng)
    n = _navigator(rng, r)
    u, info = n.safe_command_info(state(rng, r), obstacles(rng))
    return u, info["v_obs"]


def _tracker(rng):
    import continuum_nav as cn

    kw = {k: positive(rng, t) for k, t in [("memory", 0.5), ("margin_rate", 0.02)] if rng.random() < 0.2}
    for k in ("smoothing", "position_smoothing"):
        if rng.random() < 0.2:
            kw[k] = rng.choice([0.0, 0.5, 0.99, 1.0, -0.1, float("nan"), True])
    return cn.SphereTracker(**kw)


def ep_tracker_update(rng):
    t = _tracker(rng)
    out = None
    for _ in range(rng.randint(1, 5)):
        dt = 0.01 if rng.random() < 0.8 else real(rng)
        keys = None if rng.random() < 0.7 else [rng.randint(0, 3) for _ in range(rng.randint(0, 3))]
        out = t.update(spheres_array(rng), dt, keys)
    return out


def ep_supervisor_command(rng):
    import continuum_nav as cn

    r = robot(rng)
    f = _ekf(rng, r)
    n = _navigator(rng, r)
    sup = cn.Supervisor(state(rng, r) if rng.random() < 0.9 else floats(rng, (r.n_tendons,), 0.01), 0.01 if rng.random() < 0.8 else real(rng))
    q = r.tendon_limits.mean(axis=1)
    out = None
    for _ in range(rng.randint(1, 4)):
        f.step(np.zeros(r.n_tendons), r.tips(q) if rng.random() < 0.7 else floats(rng, (r.n_segments, 3), 0.3))
        u, info = sup.command(f, n, obstacles(rng))
        out = (u, sup.dead_reckoned, info["v_obs"])
    return out


def ep_spheres(rng):
    import continuum_nav as cn

    s = cn.Spheres(spheres_array(rng), None if rng.random() < 0.5 else floats(rng, (rng.randint(0, 3), 3), 0.05))
    return s.array, s.velocities


def ep_pointcloud(rng):
    import continuum_nav as cn

    m = rng.randint(0, 5)
    voxel = None if rng.random() < 0.7 else positive(rng, 0.002)
    c = cn.PointCloud(floats(rng, (m, 3), 0.2), voxel_size=voxel)
    return c.points, c.clearance_error


def ep_electric(rng):
    import continuum_nav as cn

    away = np.array([1.0, 0.0, 0.0]) if rng.random() < 0.5 else floats(rng, (3,), 1.0)
    kw = {k: positive(rng, t) for k, t in [("eta", 1.0), ("rho0", 0.04), ("max_speed", 0.05)] if rng.random() < 0.5}
    return cn.fields.electric_velocity(positive(rng, 0.01) if rng.random() < 0.7 else real(rng), away, **kw)


def ep_magnetic(rng):
    import continuum_nav as cn

    la = np.array([0.0, 0.0, 1.0]) if rng.random() < 0.6 else floats(rng, (3,), 1.0)
    kw = {k: positive(rng, t) for k, t in [("c", 1.0), ("rb", 0.04), ("collinear_tol", 0.02)] if rng.random() < 0.4}
    if rng.random() < 0.2:
        kw["prefer"] = floats(rng, (3,), 1.0)
    return cn.fields.magnetic_force(floats(rng, (3,), 0.05), la, **kw)


def ep_clearance(rng):
    """+inf is the clearance to no obstacles; NaN never."""
    from continuum_nav import _core

    r = robot(rng)
    q = state(rng, r) if rng.random() < 0.7 else np.array([state(rng, r) for _ in range(2)])
    kw = {}
    if rng.random() < 0.3:
        kw["points_per_segment"] = count(rng, 5)
    if rng.random() < 0.3:
        kw["refine"] = rng.choice([True, False])
    c = np.asarray(_core.clearance(r, q, spheres_array(rng), **kw))
    return np.where(np.isposinf(c), 0.0, c)


def _obstacle_dicts(rng):
    _load_builtin()
    src = [o for d in _BUILTIN.values() for o in d.get("obstacles", [])]
    obs = [dict(rng.choice(src)) for _ in range(rng.randint(0, 3))] if src else []
    return mutate(rng, {"o": obs}, rng.randint(0, 2), 2)["o"] if rng.random() < 0.5 else obs


def ep_spheres_at(rng):
    from continuum_nav import _core

    t = floats(rng, (rng.randint(0, 4),), 5.0) if rng.random() < 0.8 else real(rng)
    return _core.spheres_at(_obstacle_dicts(rng), t)


def ep_world_spheres_at(rng):
    from continuum_nav import world

    return world.spheres_at(_obstacle_dicts(rng), real(rng) if rng.random() < 0.4 else rng.uniform(0, 10))


def ep_world_goals(rng):
    from continuum_nav import world

    _load_builtin()
    goals = [g for d in _BUILTIN.values() for g in d.get("goals", [])]
    gl = mutate(rng, {"g": [dict(rng.choice(goals)) for _ in range(rng.randint(1, 3))]}, rng.randint(0, 2), 2)["g"]
    seq = world.GoalSequence(gl)
    out = []
    for _ in range(rng.randint(1, 4)):
        t = rng.uniform(0, 20) if rng.random() < 0.8 else real(rng)
        p, v = seq.target(t)
        seq.advance(t, rng.uniform(0, 0.01) if rng.random() < 0.8 else real(rng), 5e-3 if rng.random() < 0.8 else real(rng))
        out += [p, v, float(seq.finished(t)), float(seq.index)]
    return out


def _scenario_dict(rng) -> dict[str, Any]:
    _load_builtin()
    d = shortened(_BUILTIN[rng.choice(sorted(_BUILTIN))])
    return mutate(rng, d, rng.randint(0, 3))


def keyed(make: Callable[[], Any]) -> Any:
    """A scenario from `make`; an error that names no key path is a defect (an AssertionError,
    counted as other-exception)."""
    try:
        return make()
    except ValueError as e:
        if not names_key_path(str(e)):
            raise AssertionError(f"scenario error without a key path: {e}") from None
        raise


def ep_scenario_from_dict(rng):
    import continuum_nav as cn

    d = _scenario_dict(rng)
    return run_scenario(keyed(lambda: cn.Scenario.from_dict(d)))


def ep_scenario_from_json(rng):
    import continuum_nav as cn

    text = json.dumps(_scenario_dict(rng))
    return run_scenario(keyed(lambda: cn.Scenario.from_json(text)))


def ep_scenario_from_toml(rng):
    import continuum_nav as cn

    _load_builtin()
    text = _BUILTIN_TEXT[rng.choice(sorted(_BUILTIN_TEXT))]
    text = re.sub(r"(?m)^duration\s*=.*$", f"duration = {SHORT}", text)
    text = mutate_toml(rng, text, rng.randint(0, 3))
    return run_scenario(keyed(lambda: cn.Scenario.from_toml(text)))


def ep_scenario_parts(rng):
    import continuum_nav as cn

    _load_builtin()
    sc = cn.Scenario.from_dict(shortened(_BUILTIN[rng.choice(sorted(_BUILTIN))]))
    r = sc.robot()
    nav = sc.navigator()
    est = sc.estimator()
    back = cn.Scenario.from_toml(sc.to_toml())
    assert back == sc and cn.Scenario.from_json(sc.to_json()) == sc
    return r.lengths, nav.goal, est.state, sc.goal_sequence().target(rng.uniform(0, 5))[0]


def ep_simulate(rng):
    import continuum_nav as cn

    _load_builtin()
    sc = cn.Scenario.from_dict(shortened(_BUILTIN[rng.choice(sorted(_BUILTIN))]))
    method = rng.choice([None, "guarded", "electric", "magnetic", "none", "x", 3])
    seed = rng.choice([None, 0, 1, 2**64 - 1, 2**64, -1, True, 1.5, "1", 10**30])
    return cn.simulate(sc, method, seed, record=rng.random() < 0.7)


ENTRY_POINTS: dict[str, Callable[[random.Random], Any]] = {
    "Robot.uniform": ep_robot_uniform,
    "Robot": ep_robot_new,
    **ROBOT_METHODS,
    "MultistageEKF": ep_ekf_new,
    "MultistageEKF.step": ep_ekf_step,
    "MultistageEKF.state": ep_ekf_state,
    "Navigator": ep_navigator_new,
    "Navigator.command_info": ep_navigator_command,
    "Navigator.goal": ep_navigator_goal,
    "Navigator.safe_command_info": ep_navigator_safe,
    "SphereTracker.update": ep_tracker_update,
    "Supervisor.command": ep_supervisor_command,
    "Spheres": ep_spheres,
    "PointCloud": ep_pointcloud,
    "fields.electric_velocity": ep_electric,
    "fields.magnetic_force": ep_magnetic,
    "clearance": ep_clearance,
    "spheres_at": ep_spheres_at,
    "world.spheres_at": ep_world_spheres_at,
    "world.GoalSequence": ep_world_goals,
    "Scenario.from_dict": ep_scenario_from_dict,
    "Scenario.from_json": ep_scenario_from_json,
    "Scenario.from_toml": ep_scenario_from_toml,
    "Scenario parts": ep_scenario_parts,
    "simulate": ep_simulate,
}


def _self_test(rng):
    """FUZZ_SELF_TEST=1: calls that abort, hang or return, to check that workers isolate them."""
    r = rng.random()
    if r < 0.3:
        os.abort()
    if r < 0.5:
        time.sleep(3600)
    return 1.0


if os.environ.get("FUZZ_SELF_TEST") == "1":
    ENTRY_POINTS = {"self-test": _self_test}
NAMES = list(ENTRY_POINTS)


