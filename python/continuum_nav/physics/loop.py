"""The closed loop of Fig. 11.6 on the Cosserat plant (the slow path of ``cn.simulate``).

Per control tick k (length dt): read the tip trackers on the rod's real segment ends, one
``cn.MultistageEKF.step``, sense the obstacles from the rod's real body (the core's
``SphereTracker``: velocities and memory), one ``cn.Supervisor.command`` (the navigator on a
trusted estimate, else its safe mode on the dead-reckoned state, as ``simulate``), record, then hand the
tendon rates to the tendon-length controller and integrate the rod over dt (PyElastica, tens to
hundreds of rod steps). The estimator and navigator are the Rust ones; the per-tick work in
Python is the plant, the sensors and the bookkeeping, which is why this path is slow (see
``metrics["plant_us_per_tick"]``).

Recorded as :class:`continuum_nav.Result`, with the metrics of the Rust loop (same keys,
same definitions) measured on the rod: ``q_true`` is the tendon deviations measured on the rod's
shape (:meth:`CosseratPlant.q_measured`), ``tips_true`` the real segment ends, ``clearance`` the
distance of the rod's real centreline to the sphere surfaces minus the rod radius. Extra metrics:
``plant`` ("cosserat"), ``plant_us_per_tick``, ``rod_steps_per_tick``, ``max_penetration`` [m],
``max_tension`` [N], ``shape_error_rms`` / ``shape_error_max`` [m] (rod tips against the
constant-curvature tips of the measured q: the model mismatch the estimator faces),
``body_error_p99`` / ``body_error_max`` [m] (per tick after convergence, the largest distance of
the estimated backbone from the rod's: what the navigator's safety margin must cover).
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

from .. import _core
from .._core import Scenario
from ..result import RecordedResult
from .plant import CosseratPlant, PlantParams
from .sensing import ObstacleSensor, TipSensor
from .world import GoalSequence, obstacle_center, spheres_at


def _ekf(sc: dict[str, Any], robot) -> Any:
    """The scenario's estimator, built by the core (its defaults are the estimator's own)."""
    return Scenario.from_dict(sc).estimator()


def _mover(o: dict[str, Any]) -> Callable[[float], np.ndarray]:
    """The centre of obstacle o as a function of scenario time."""
    return lambda t: obstacle_center(o, t)


def simulate_cosserat(scenario: Scenario, method: str | None = None, seed: int | None = None, **settings: Any) -> RecordedResult:
    """Runs ``scenario`` on the Cosserat plant.

    Args:
        scenario: a validated :class:`continuum_nav.Scenario` (its ``[plant]`` table sets the rod).
        method: "guarded", "electric", "magnetic" or "none"; default: the scenario's.
        seed: noise seed; default: the scenario's.
        **settings: extra :class:`PlantParams` settings not in the scenario schema
            (``contact_stiffness``, ``contact_damping``, ``time_step_safety``, ``settle_time``).

    Returns:
        The :class:`continuum_nav.Result`.
    """
    sc = scenario.to_dict()
    robot = scenario.robot()
    nav_spec = dict(sc.get("navigator", {}))
    method = method or nav_spec.pop("method", "magnetic")
    nav_spec.pop("method", None)
    if method not in ("electric", "magnetic", "none"):
        raise ValueError(f"method: expected one of 'electric', 'magnetic', 'none', got {method!r}")
    seed = int(sc.get("seed", 0) if seed is None else seed)
    params = PlantParams.from_scenario(sc.get("plant", {}), **settings)
    dt = float(sc["dt"])
    n, n3 = robot.n_segments, robot.n_tendons
    obstacles = sc.get("obstacles", [])
    q0 = np.asarray(sc.get("initial", {}).get("q") or np.zeros(n3), dtype=float)
    plant = CosseratPlant(robot, params, q0, [(float(o["radius"]), _mover(o)) for o in obstacles])

    rng = np.random.Generator(np.random.PCG64(seed))
    ekf = _ekf(sc, robot)
    goals = GoalSequence(sc["goals"])
    g0, _ = goals.target(0.0)
    nav = _core.Navigator(robot, method=method, goal=g0, dt=dt, **nav_spec)
    tip_sensor = TipSensor(sc.get("sensor", {}))
    obs_sensor = ObstacleSensor(sc.get("sensor", {}))
    tracker = _core.SphereTracker(**sc.get("tracker", {}))  # velocities and memory, as simulate
    supervisor = _core.Supervisor(ekf.state, dt)  # navigation, or safe mode while not trusted
    sense_sig = np.asarray(robot.backbone_sigmas(10))
    sense_rad = plant.radius_at(sense_sig)
    rmse_sig = np.asarray(robot.backbone_sigmas(10))
    tolerance = float(sc.get("goal_tolerance", 5e-3))
    stop_at_goal = bool(sc.get("stop_at_goal", False))
    ticks = int(round(float(sc["duration"]) / dt)) + 1

    rec: dict[str, list] = {k: [] for k in ("t", "q_true", "q_est", "commands", "measurements", "tips_true", "tips_est",
                                            "goals", "spheres", "clearance", "tip_error", "ready", "active_segments")}
    u_prev = np.zeros(n3)
    t_est = t_nav = t_plant = 0.0
    nav_ticks = filtered = 0
    modes = {"navigate": 0, "hold": 0, "retreat": 0}
    tip_se = bb_se = 0.0
    tip_cnt = bb_cnt = 0
    len_max = len_sum = 0.0
    path = 0.0
    last_tip = None
    ready_time = None
    shape_se, shape_max, max_pen, max_tau = 0.0, 0.0, 0.0, 0.0
    body_err: list[float] = []  # per ready tick: largest distance of estimated from real backbone
    for step in range(ticks):
        t = step * dt
        spheres = spheres_at(obstacles, t)
        tips = plant.tips()
        y = tip_sensor.read(tips, rng)
        t0 = time.perf_counter()
        q_hat = np.asarray(ekf.step(u_prev, y))
        t_est += time.perf_counter() - t0
        goal, goal_vel = goals.target(t)
        nav.goal = goal
        nav.goal_velocity = goal_vel
        body = plant.backbone(sense_sig)
        seen_s, seen_p = obs_sensor.sense(body, sense_rad, spheres, rng)
        rows, vel, _ages = tracker.update(seen_s, dt)
        if ekf.ready and ready_time is None:
            ready_time = t
        seen: list[Any] = [_core.Spheres(rows, velocities=vel)] if len(rows) else []
        if len(seen_p):
            seen.append(_core.PointCloud(seen_p))
        t1 = time.perf_counter()
        u, info = supervisor.command(ekf, nav, seen or None)
        u = np.asarray(u)
        modes[str(info["mode"])] += 1
        if info["mode"] == "navigate":
            t_nav += time.perf_counter() - t1
            filtered += int(bool(info["filtered"]))
            nav_ticks += 1

        q_true = plant.q_measured()
        tip = tips[-1]
        tip_error = float(np.linalg.norm(tip - goal))
        clearance = plant.clearance(spheres)
        est_tips = np.asarray(robot.tips(q_hat))
        for k, v in (("t", t), ("q_true", q_true), ("q_est", q_hat), ("commands", u), ("measurements", y),
                     ("tips_true", tips), ("tips_est", est_tips), ("goals", goal), ("spheres", spheres),
                     ("clearance", clearance), ("tip_error", tip_error), ("ready", bool(ekf.ready)),
                     ("active_segments", int(ekf.active_segments))):
            rec[k].append(v)
        model_err = np.linalg.norm(np.asarray(robot.tips(q_true)) - tips, axis=1)
        shape_se += float((model_err ** 2).sum())
        shape_max = max(shape_max, float(model_err.max()))
        max_pen = max(max_pen, -clearance if np.isfinite(clearance) else 0.0)
        max_tau = max(max_tau, float(plant.tensions().max()))
        if ekf.ready:
            tip_se += float(((est_tips - tips) ** 2).sum())
            tip_cnt += n
            bb_err = np.asarray(robot.position(q_hat, rmse_sig)) - plant.backbone(rmse_sig)
            bb_se += float((bb_err ** 2).sum())
            bb_cnt += len(rmse_sig)
            body_err.append(float(np.linalg.norm(bb_err, axis=1).max()))
        dl = np.abs(np.asarray(robot.arc_lengths(q_true)) - np.asarray(robot.lengths))
        len_max = max(len_max, float(dl.max()))
        len_sum += float(dl.sum())
        if last_tip is not None:
            path += float(np.linalg.norm(tip - last_tip))
        last_tip = tip
        goals.advance(t, tip_error, tolerance)
        if stop_at_goal and goals.finished(t):
            break
        # Plant: the rates go to the tendon-length controller; the rod moves over the tick.
        t2 = time.perf_counter()
        plant.command(u)
        plant.advance(dt)
        t_plant += time.perf_counter() - t2
        u_prev = u

    ticks_run = len(rec["t"])
    clearance_arr = np.asarray(rec["clearance"], dtype=float)
    min_clearance = float(clearance_arr.min()) if ticks_run else float("inf")
    position_goals = sum(1 for g in sc["goals"] if g.get("position") is not None)
    goals_reached = sum(1 for r in goals.reached if r is not None)
    reached = position_goals > 0 and goals_reached == position_goals
    time_to_goal = next((r for r in reversed(goals.reached) if r is not None), None) if reached else None
    ready_step = ekf.ready_step
    health = ekf.health
    metrics = {
        "method": method,
        "seed": seed,
        "ticks": ticks_run,
        "duration": float(rec["t"][-1]) if ticks_run else 0.0,
        "collided": bool(min_clearance < 0.0),
        "min_clearance": min_clearance,
        "reached": bool(reached),
        "goals_reached": goals_reached,
        "position_goals": position_goals,
        "time_to_goal": time_to_goal,
        "final_tip_error": float(rec["tip_error"][-1]) if ticks_run else float("nan"),
        "path_length": path,
        "ready_time": (max(ready_step - 1, 0) * dt) if ready_step is not None else ready_time,
        "stage_times": [max(s - 1, 0) * dt for s in ekf.join_steps],
        "tip_rmse": float(np.sqrt(tip_se / tip_cnt)) if tip_cnt else None,
        "backbone_rmse": float(np.sqrt(bb_se / bb_cnt)) if bb_cnt else None,
        "max_length_change": len_max,
        "mean_length_change": len_sum / (ticks_run * n) if ticks_run else 0.0,
        "us_per_tick": 1e6 * (t_est / max(ticks_run, 1) + t_nav / max(nav_ticks, 1)),
        "estimator_us_per_tick": 1e6 * t_est / max(ticks_run, 1),
        "navigator_us_per_tick": 1e6 * t_nav / max(nav_ticks, 1),
        "rejected_readings": int(ekf.rejected),
        "filtered_ticks": filtered,
        "hold_ticks": modes["hold"],
        "retreat_ticks": modes["retreat"],
        **{f"health_{k}": int(c) for k, c in health["counts"].items()},
        "reinits": int(health["reinits"]),
        "plant": "cosserat",
        "plant_us_per_tick": 1e6 * t_plant / max(ticks_run - 1, 1),
        "rod_steps_per_tick": plant.steps_per(dt),
        "max_penetration": max_pen,
        "max_tension": max_tau,
        "shape_error_rms": float(np.sqrt(shape_se / max(ticks_run * n, 1))),
        "shape_error_max": shape_max,
        "body_error_p99": float(np.percentile(body_err, 99)) if body_err else None,
        "body_error_max": max(body_err) if body_err else None,
    }
    arrays: dict[str, Any] = {k: np.asarray(v, dtype=bool if k == "ready" else (np.uint32 if k == "active_segments" else float))
              for k, v in rec.items()}
    arrays["spheres"] = arrays["spheres"].reshape(ticks_run, len(obstacles), 4)
    used = dict(sc)
    used["navigator"] = {**sc.get("navigator", {}), "method": method}
    used["seed"] = seed
    return RecordedResult(**arrays, metrics=metrics, scenario=Scenario.from_dict(used), method=method, seed=seed)
