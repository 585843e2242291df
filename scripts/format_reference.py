#!/usr/bin/env python3
"""Generates docs/scenario-format.md, the scenario format reference, from the schema itself.

Every key, its default and whether it is required come from the scenario parser
(``continuum_nav.Scenario``): the defaults from ``to_dict()`` of small probe scenarios, "required"
from removing the key from a probe and seeing the parser refuse it. Only the one-line
descriptions are written by hand, in :data:`DESCRIPTIONS` (the one place they live), and
``tests/test_scenario_format.py`` fails when a key of the schema has no description, when a
described key is not accepted by the schema, or when the committed page differs from what this
script writes now. So the page cannot drift from the parser.

Usage: ``python scripts/format_reference.py`` (writes the page), ``--check`` (exit 1 when the
committed page is out of date), ``--stdout``.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import continuum_nav as cn
from continuum_nav import _core

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "scenario-format.md"

#: The smallest valid scenario: one goal, everything else at its default.
MINIMAL_TOML = "[[goals]]\nposition = [0, 0, 0.25]"
MINIMAL: dict[str, Any] = {"goals": [{"position": [0.0, 0.0, 0.25]}]}

_SEGMENT = {"length": 0.1, "tendon_offset": 0.01, "radius": 0.012, "tendon_min": -0.015, "tendon_max": 0.015, "rate_max": 0.02}
_METHODS = ", ".join(f'`"{m}"`' for m in _core.METHODS)

#: One line per key path (``table.key``, ``[]`` for an entry of an array of tables). The one place
#: the descriptions live; units in brackets.
DESCRIPTIONS: dict[str, str] = {
    # top level
    "name": "Scenario name (`continuum-nav list`, output folder names).",
    "description": "One-line description (`continuum-nav list`, `validate`).",
    "dt": "Tick length [s]: plant, sensors, estimator and navigator all run once per tick.",
    "duration": "Simulated time [s] (at most 1e6 ticks of `dt`, and a full record of at most 2 GiB: about 0.5 kB per tick for 3 segments plus 32 B per obstacle).",
    "seed": "Seed of the sensor noise; `simulate(seed=...)` and `run --seed` override it.",
    "goal_tolerance": "Tip distance [m] below which a position goal counts as reached.",
    "stop_at_goal": "End the run once the last goal is reached (and held for its `hold`).",
    # [robot]
    "robot.segments": "Number N of uniform segments (at most 100); ignored when `[[robot.segment]]` is given.",
    "robot.length": "Nominal length L of each segment [m], in [1e-4, 100].",
    "robot.tendon_offset": "Distance d of the tendons from the backbone [m], in [1e-6, 100] (the bend is the tendon difference over d).",
    "robot.radius": "Body radius [m], for clearance, in [0, 100].",
    "robot.tendon_min": "Lower limit of each tendon deviation [m]; when absent -0.15 L.",
    "robot.tendon_max": "Upper limit of each tendon deviation [m], at most L; when absent +0.15 L.",
    "robot.rate_max": "Largest tendon rate magnitude [m/s], at most 1000 L per second; when absent 0.2 L per second.",
    "robot.segment": "Explicit per-segment parameters, one `[[robot.segment]]` table per segment, base first "
                     "(replaces the uniform keys above).",
    # [[robot.segment]]
    "robot.segment[].length": "Nominal length L_i of this segment [m], in [1e-4, 100].",
    "robot.segment[].tendon_offset": "Distance d_i of its tendons from the backbone [m], in [1e-6, 100].",
    "robot.segment[].radius": "Body radius r_i [m], for clearance, in [0, 100].",
    "robot.segment[].tendon_min": "Lower limit of each tendon deviation [m] (negative: shortening).",
    "robot.segment[].tendon_max": "Upper limit of each tendon deviation [m], at most L_i.",
    "robot.segment[].rate_max": "Largest tendon rate magnitude [m/s].",
    # [initial]
    "initial.q": "True tendon state at t = 0 [m]: 3N deviations, `q[3i+j]` tendon j of segment i; when absent straight.",
    "initial.q_estimate": "Initial estimate [m] of segment 1 (and of the others before they join); when absent straight.",
    # [sensor]
    "sensor.noise": "Standard deviation of each tip-position coordinate [m], at most 1e3 (its square is the default measurement variance).",
    "sensor.dropout": "Probability that a tip reading is missing in a tick.",
    "sensor.outlier_rate": "Probability that a tip reading is an outlier.",
    "sensor.outlier_scale": "Standard deviation of an outlier's error [m].",
    "sensor.obstacle_range": "Obstacles are seen when their surface is within this distance of the body surface [m].",
    "sensor.obstacle_model": '`"spheres"`: whole spheres once seen; `"points"`: only sampled points of their visible surface.',
    "sensor.points_per_obstacle": "Surface points per sphere for `obstacle_model = \"points\"`, in [1, 100000].",
    "sensor.obstacle_noise": "Standard deviation of the obstacle sensor's position error [m].",
    "sensor.voxel_size": "Edge of the voxels the sensed points are down-sampled on (one point, the voxel centre, per occupied voxel) [m]; 0: off. The clearance error it adds, at most half a voxel diagonal, is added to the safety margin.",
    "sensor.camera": "A depth camera (table below); when present the obstacles are what it sees, a point cloud of the visible "
                     "surface (occluded parts and whatever the robot's own body hides are not seen), down-sampled on `voxel_size`; "
                     "`obstacle_model`, `points_per_obstacle` and `obstacle_range` then do not apply.",
    # [sensor.camera]
    "sensor.camera.position": "Optical centre, fixed in the world [m].",
    "sensor.camera.look_at": "A point on the optical axis [m], other than `position`.",
    "sensor.camera.up": "World direction that is up in the image; not parallel to the optical axis.",
    "sensor.camera.width": "Image columns, in [1, 4096] (one ray per pixel; width * height at most 4194304).",
    "sensor.camera.height": "Image rows, in [1, 4096].",
    "sensor.camera.horizontal_fov": "Horizontal field of view [rad], in (0, pi); square pixels.",
    "sensor.camera.min_range": "Nearest range measured along a ray [m]; a nearer surface gives no point but still hides what is behind it.",
    "sensor.camera.max_range": "Farthest range measured along a ray [m], more than `min_range`.",
    "sensor.camera.noise": "Standard deviation of the range error along each ray [m] (the camera's own seeded stream).",
    "sensor.camera.dropout": "Probability that a pixel gives no reading.",
    "sensor.camera.body_samples": "Capsules per segment of the chain that stands for the robot's body when it hides what is behind it, in [1, 100].",
    "sensor.camera.depth_bound": "The stated bound on how far any obstacle extends behind the surface the camera sees, along the "
                                 "view ray [m], in [0, 1] (at least the largest obstacle's depth); points behind every second "
                                 "pixel's surface stand for the unseen side (docs/safety.md item 7); 0: off, the unseen side "
                                 "counts as free.",
    "sensor.camera.orientation": "The optical frame's orientation (x right, y down, z along the optical axis) as a unit quaternion "
                                 "`[w, x, y, z]`; when given it replaces `look_at` and `up`.",
    "sensor.cameras": "Further depth cameras, one `[[sensor.cameras]]` table each with `[sensor.camera]`'s keys, fused with "
                      "`[sensor.camera]` (if any) by the map (`[sensor.map] enabled = true` is then required).",
    "sensor.map": "The camera map (table below): the depth frames fused into a voxel map whose occupied and "
                  "unknown-near-surface cells the navigator gets (docs/point-clouds.md, \"Camera map\").",
    # [sensor.map]
    "sensor.map.enabled": "Fuse the camera frames into the map (else the navigator gets each frame's points); required with several cameras.",
    "sensor.map.voxel": "Voxel edge [m], in (0, 0.1]; the cloud's distance error is half its diagonal.",
    "sensor.map.range": "Cells within this distance of the body surface go to the navigator [m], in (0, 1].",
    "sensor.map.unknown_depth": "Cap on the unseen depth behind a seen surface that counts as occupied [m], in (0, 1] (the shadow's "
                                "own bound: the visible front mirrored about its cluster's middle plane).",
    "sensor.map.persistence": "A cell not confirmed for this long is dropped [s], in (0, 3600].",
    "sensor.map.speed_bound": "Speed bound of any surface [m/s], in (0, 10]: the uncertainty of a velocity not yet estimated.",
    "sensor.map.range_noise": "Standard deviation of the camera's range noise [m], in [0, 0.1] (widens the carving tolerance and the shadow's bound).",
    "sensor.map.cluster_jump": "Range jump between neighbouring pixels that separates two surface clusters [m], in (0, 1].",
    "sensor.map.settle": "Frames a cluster is followed before its velocity counts as known, in [1, 1000].",
    # [estimator]
    "estimator.process_noise": "Process noise variance per tendon per tick [m^2].",
    "estimator.measurement_noise": "Measurement noise variance per coordinate [m^2]; when absent `sensor.noise` squared.",
    "estimator.threshold": "Tip-error threshold delta of Algorithm 1 [m]: the next segment joins below it.",
    "estimator.initial_covariance": "Initial variance of a joining segment's tendon states [m^2].",
    "estimator.init_state": '`"arc"`: a joining segment starts as the single arc through its measured tip; `"straight"`: straight.',
    "estimator.outlier_gate": "Chi-square gate on each reading's normalised innovation; 0 disables it.",
    "estimator.acquisition": '`"reacquire"`: a tip is gated only once its segments are acquired, a lockout starts a fresh multistage pass '
                             'from the readings, a clamp widens the covariance (docs/estimation.md); `"gated"`: the behaviour before.',
    "estimator.error_smoothing": "Weight of the previous value in the exponentially smoothed tip error.",
    "estimator.all_segments": "Every segment active from the first step (the plain EKF).",
    # [estimator.health]
    "estimator.health.enabled": "Run the health monitor. false: no statistic, flag, isolation, lockout, model-error adaptation or actuator "
                                "model; the estimate is trusted once ready, as the chapter's estimator has it (docs/reproduction.md, "
                                "\"What stays on under published\").",
    "estimator.health.window": "Window of the health statistics [ticks].",
    "estimator.health.rejected_rate": "Flag `rejecting` when a tip sensor's rejected fraction over the window exceeds this.",
    "estimator.health.nis_limit": "Flag `inconsistent` when the mean NIS of the accepted readings over the window exceeds this (3 when consistent).",
    "estimator.health.bias_limit": "Flag `biased_sensor` (held, see `hold_ticks`) when a sensor's `|sum of whitened innovations|^2 / k` over the window "
                                   "(chi-square, 3 dof, for an unbiased sensor) exceeds this.",
    "estimator.health.stuck_ticks": "Flag `stuck_sensor` (held) after this many identical readings in a row while the tendons are commanded to move.",
    "estimator.health.min_motion": "Least commanded tendon motion over the window for the actuator check [m].",
    "estimator.health.consistency": "Flag `actuator` (held) when the estimate missed more than this fraction of a tendon's commanded motion.",
    "estimator.health.actuator_sigmas": "... and the missing motion exceeds this many posterior standard deviations of the tendon's estimate.",
    "estimator.health.lockout_ticks": "Rejected readings of one sensor in a row that count as a lockout: the filter is "
                                      "re-initialised and the estimate must re-converge before it is trusted.",
    "estimator.health.hold_ticks": "Ticks a held flag (`stuck_sensor`, `biased_sensor`, `actuator`) stays raised after its evidence clears.",
    "estimator.health.isolate": "Isolate the faults the monitor can name (docs/faults.md): a stuck tendon column is identified, held fixed by the "
                                "estimator's prediction and the navigator (its column leaves the Jacobians, its rate bound is 0); a biased tip "
                                "sensor is excluded from the update while its evidence lasts; the estimate stays trusted with these flags. "
                                "false: every flag means safe mode (the behaviour before).",
    "estimator.health.identify_window": "Memory of the stuck-column likelihood-ratio statistics (exponential forgetting) [ticks].",
    "estimator.health.identify_sigmas": "A tendon column is stuck when its likelihood-ratio statistic exceeds this squared ...",
    "estimator.health.stuck_fraction": "... and the fraction of its commanded motion missing lies within [stuck_fraction, 1/stuck_fraction].",
    "estimator.health.identify_ticks": "Ticks in a row the same column must be named stuck before it is held fixed (latched until reset_health).",
    "estimator.health.noise_scale_max": "Largest factor on `process_noise` while the innovations show model error (a persistent mean under consistent innovations, "
                                        "docs/estimation.md): then no `biased_sensor` flag but a filter that follows; 1 disables.",
    "estimator.health.model_error_from": "From when on the model-error test may act: \"auto\" (\"ready\" on a plant other than the constant-curvature model, "
                                         "\"settled\" on it), \"settled\" (two windows after the estimate is ready; a mean before is flagged `biased_sensor`) or \"ready\".",
    "estimator.health.identify_actuator": "With `isolate`: identify an actuator model (first-order lag time constant, rate cap) from the innovations "
                                          "(a likelihood-ratio bank over a grid of candidates, docs/faults.md) and predict with its rates once "
                                          "identified; until then the prediction uses the commanded rates, as with false.",
    # [navigator]
    "navigator.method": f"Repulsion method, one of {_METHODS}.",
    "navigator.priority": '`"sum"`: eq. 11.14; `"nullspace"`: the repulsion in the null space of the tip task.',
    "navigator.gain": "Attractive gain k of eq. 11.11 [1/s].",
    "navigator.max_tip_speed": "Largest attractive tip speed [m/s].",
    "navigator.eta": "Electric gain eta of eq. 11.12 [m^4/s].",
    "navigator.rho0": "Electric influence distance rho_0 [m].",
    "navigator.psp_per_segment": "Points subjected to potentials per segment (electric method), in [1, 1000].",
    "navigator.c": "Magnetic gain c of eq. 11.18 [m^4/s].",
    "navigator.rb": "Magnetic influence distance r_b of eq. 11.26 [m].",
    "navigator.max_repulsive_speed": "Largest repulsive speed [m/s].",
    "navigator.collinear_tol": "Sine of the angle between r and the backbone below which the 90-degree shadow current is used.",
    "navigator.damping": "Damping of the pseudo-inverses near singularities [m].",
    "navigator.profile": "\"project\" (the project's additions: safety filter, repulsion speed cap) or \"published\" (a chapter method exactly as published; not with method = \"guarded\").",
    "navigator.contact_points": "Body points the chapter methods' field acts on: \"chapter\" (PSPs for electric, the continuous backbone for magnetic), \"backbone\" or \"psp\" (the same set for both).",
    "navigator.barrier_distance": "Safety filter: below this clearance [m] the closest body point may approach an obstacle "
                                  "no faster than `barrier_rate * (clearance - barrier_margin)`; 0 disables the filter.",
    "navigator.barrier_margin": "Clearance the safety filter keeps [m].",
    "navigator.barrier_rate": "Rate of the barrier's allowed approach [1/s].",
    "navigator.windup_band": "Anti-windup [m]: where the integral of the commanded rates runs ahead of the estimate by more than this, no rate "
                             "widens the gap and the excess unwinds over 0.5 s, and the barrier rows do not count on that tendon; 0 (default) disables "
                             "(for a rod whose tendons go slack, docs/physics.md: on the model's own plant outlier-driven estimate jumps trip it).",
    "navigator.slack_band": "Slack bound [m]: no command lets a tendon's commanded length (the commanded deviations summed over the segments "
                            "it runs through) exceed its estimated path length by more than this, and an excess unwinds over 0.5 s (rows of the "
                            "safety filter, dropped where they and the obstacle rows cannot hold together), and the tip task is fitted to it (a "
                            "tendon it holds gives its share of the tip velocity to the others); 0 disables; absent: 0.3 mm where "
                            "`[plant] model` is not the constant-curvature model (a rod's tendons go slack), off on it and in the ROS node.",
    "navigator.measured_approach": "Which approach of the body the safety filter bounds: \"auto\" (\"always\" on a plant other than the constant-curvature model, \"adapted\" on it), \"adapted\" (the commanded approach until the innovations show model error, then the measured one too) or \"always\" (the measured approach from the first trusted estimate).",
    "navigator.feedforward": "Feed a moving goal's velocity forward.",
    "navigator.safe_mode": "While the estimate is not trusted (not ready or unhealthy): hold, and back away from obstacles "
                           "approaching the dead-reckoned body (docs/safety.md \"Safe mode\"); false: zero rates.",
    "navigator.safe_distance": "Safe mode backs away from obstacles closer than this to the body [m].",
    "navigator.escape": "Guarded: when the tip stalls away from the goal, plan a tendon-space path (anytime RRT-Connect to inverse-kinematics goal states, a bounded number of state checks per tick) and follow it through the safety filter; false: the reactive command alone; absent: on where `[plant] model` is the constant-curvature model and in the ROS node, off on other plants (the rod does not follow the model's tendon-space paths: docs/physics.md).",
    "navigator.fit_null_space": "Guarded: keep the null-space avoidance a null-space motion at the tendon limits (a tendon it would drive past its limit is held there and the rest re-projected on the free tendons); false: the rate box clips it and the tip may give way.",
    "navigator.fit_task": "Guarded: keep the tip task inside the tendon limits (a tendon its rates would drive past its deviation limit is held there and its share of the tip velocity asked of the others); false: the limit clips it (default; opt-in, docs/navigator.md).",
    "navigator.null_space_rate": "Guarded: the null-space avoidance is scaled as a whole (its direction kept, so it stays a null-space motion) until no tendon's share exceeds this fraction of its rate limit "
                                 "(near the base a body point barely moves with the tendons, and the pseudo-inverse asks rates far past every limit); 0: unscaled (the navigator before it, docs/navigator.md).",
    "navigator.null_space_goal_radius": "Guarded: within this tip error of the goal [m] the null-space avoidance is off, fading in linearly up to twice it, and the safety filter alone guards the body "
                                        "(near the goal the avoidance slides the body along an obstacle until the barrier takes the motion out of the tip); 0: on everywhere (default; opt-in, docs/navigator.md).",
    "navigator.yield_avoidance": "Guarded: where the safety filter takes back the null-space avoidance by rates that move the tip off the task's velocity by more than the task's own speed beyond "
                                 "what the filtered tip task alone does, the tick's command is the filtered tip task alone (the filter still guards the body); false: the filtered sum always.",
    # [tracker]
    "tracker.memory": "How long a sphere the obstacle sensor stopped reporting is kept, extrapolated with its velocity [s]; 0: no memory.",
    "tracker.margin_rate": "Growth of a remembered sphere's radius per second since it was last seen [m/s].",
    "tracker.smoothing": "Weight of the previous velocity in the smoothed velocity estimate.",
    "tracker.position_smoothing": "Weight of the predicted centre against the sensed one (alpha-beta filter); 0: sensed centres as they are.",
    "tracker.noise_sigmas": "Detection noise rule (docs/safety.md \"Obstacle motion\"): radius inflated by this many standard deviations "
                            "of the estimated centre noise, and the velocity's uncertainty this many of its standard errors; 0: off.",
    "tracker.noise_floor": "Scatter of the sensed centres left to the constant-velocity model, not taken as noise (in quadrature) [m].",
    "tracker.noise_window": "Effective number of updates in each track's running mean square of innovations (integer >= 1).",
    "tracker.speed_bound": "The bound on every obstacle's speed [m/s], in [0, 100]: the uncertainty of a velocity not (yet) "
                           "estimated, for spheres and clouds alike (the safety guarantee's speed assumption, docs/safety.md); "
                           "0 asserts a static world.",
    "tracker.velocity_window": "Effective number of updates in a noisy track's least-squares velocity (integer >= 2).",
    "tracker.cloud_link": "Neighbour distance that joins the points of a cloud into one object, whose motion is estimated "
                          "from successive clouds [m], in (0, 1].",
    # [faults]
    "faults.tip_latency": "Tip readings arrive this many ticks late (missing until the first arrives).",
    "faults.actuator_lag": "First-order time constant of the tendon actuators [s]; 0: none.",
    "faults.rate_saturation": "The actuators saturate at this tendon rate [m/s]; 0: no saturation beyond the rate limits.",
    "faults.stuck_sensor": "`{ tip = i, start = t }`: tip sensor i (0-based) repeats its reading from time t [s] on.",
    "faults.biased_sensor": "`{ tip = i, vector = [x, y, z], start = t }`: tip sensor i reads offset by the vector [m] from time t [s].",
    "faults.stuck_tendon": "`{ index = j, start = t }`: tendon j (0..3N) stops moving from time t [s] on.",
    "faults.outlier_bursts": "`{ rate = r, length = k, scale = s }`: bursts of k ticks in which every tip reading gets an "
                             "error of standard deviation s [m] (default 0.02), r bursts per second.",
    "faults.missed_detection": "Probability per tick that the obstacle sensor misses a sphere (or a surface point).",
    "faults.obstacle_noise": "Standard deviation of an extra position error on every detection [m].",
    # [plant]
    "plant.model": '`"constant-curvature"`: the estimator\'s own model, `q += dt u`; `"cosserat-static"`: a '
                   "quasi-static Cosserat rod with tendons (Rust, solved by shooting each tick); `\"cosserat\"`: the dynamic "
                   "PyElastica rod (the `physics` extra, slow).",
    "plant.youngs_modulus": "Young's modulus of the rod [Pa] (Cosserat plant), at most 1e12.",
    "plant.poisson_ratio": "Poisson ratio in [0, 0.5]; shear modulus E / (2 (1 + nu)) (Cosserat plant).",
    "plant.density": "Density of the rod [kg/m^3] (Cosserat plant).",
    "plant.rod_radius": "Radius of the rod's cross-section [m]; 0: each segment's body radius (Cosserat plant).",
    "plant.damping": "Linear damping constant of the rod [1/s] (Cosserat plant).",
    "plant.gravity": "Gravity along -z (Cosserat plant).",
    "plant.elements_per_segment": "Rod elements per segment, 2-1000 (Cosserat plant).",
    "plant.tension_gain": "Low-level tendon length controller: tension per metre of length error [N/m] (Cosserat plant).",
    "plant.max_tension": "Largest tendon tension [N] (Cosserat plant).",
    # [[goals]]
    "goals[].position": "A fixed goal for the tip [m], coordinates within +-1e6; exactly one of `position` and `circle`.",
    "goals[].circle": "A goal moving on a circle (inline table below); exactly one of `position` and `circle`.",
    "goals[].duration": "Move on to the next goal this long [s] after this one began; when absent no time limit.",
    "goals[].hold": "Move on this long [s] after the tip first came within `goal_tolerance`; when absent stay. "
                    "The last goal stays.",
    "goals[].circle.center": "Centre of the circle [m].",
    "goals[].circle.radius": "Radius [m].",
    "goals[].circle.period": "Seconds per revolution, 1e-6 <= |period| <= 1e6; negative: clockwise about `normal`.",
    "goals[].circle.normal": "Axis of the circle (any length but zero).",
    "goals[].circle.phase": "Angle at the start of this goal [rad].",
    # [[obstacles]]
    "obstacles[].center": "Centre of the sphere at t = 0 [m], coordinates within +-1e6.",
    "obstacles[].radius": "Radius [m].",
    "obstacles[].waypoints": "Points visited after `center`, at `speed` (with `path`); or `sinusoid`, or neither: static.",
    "obstacles[].speed": "Speed along the waypoints [m/s]; required with `waypoints`.",
    "obstacles[].path": '`"once"`: stop at the last waypoint; `"loop"`: back to the first and again; `"pingpong"`: back and forth.',
    "obstacles[].sinusoid": "Sinusoidal motion about `center` (inline table below): "
                            "`center + amplitude (sin(2 pi t / period + phase) - sin(phase))`.",
    "obstacles[].start": "The motion starts at this time [s].",
    "obstacles[].sinusoid.amplitude": "Amplitude per axis [m].",
    "obstacles[].sinusoid.period": "Period [s], in [1e-6, 1e6].",
    "obstacles[].sinusoid.phase": "Phase [rad].",
    # [[boxes]], [[planes]], [[capsules]]
    "boxes": "Static boxes (table below): in the clearance metric and seen by `[sensor.camera]` only (not by the sphere obstacle sensor).",
    "planes": "Static planes, e.g. walls (table below): in the clearance metric and seen by `[sensor.camera]` only.",
    "boxes[].center": "Centre of the box [m].",
    "boxes[].half_extents": "Half the edge lengths along the box's own x, y, z [m], each positive.",
    "boxes[].yaw": "Rotation of the box about the world z axis [rad].",
    "planes[].point": "A point of the plane [m].",
    "planes[].normal": "Direction into free space (any length but zero); the other side of the plane is solid.",
    "capsules": "Static capsules, e.g. pipes or rods (table below): in the clearance metric and seen by `[sensor.camera]` only.",
    "capsules[].a": "One end of the capsule's axis [m].",
    "capsules[].b": "The other end of the axis [m] (equal to `a`: a sphere).",
    "capsules[].radius": "Radius [m]: the capsule is every point within it of the axis segment.",
}

#: Keys that a default scenario leaves out (no default value): a valid sample each, so that the test
#: can check the parser accepts them. Paths as in :data:`DESCRIPTIONS`.
OPTIONAL_SAMPLES: dict[str, Any] = {
    "robot.tendon_min": -0.01,
    "robot.tendon_max": 0.01,
    "robot.rate_max": 0.01,
    "robot.segment": [_SEGMENT],
    "initial.q": [0.0] * 9,
    "initial.q_estimate": [0.0] * 9,
    "estimator.measurement_noise": 1e-6,
    "sensor.camera": {},
    "sensor.camera.orientation": [0.5, -0.5, 0.5, -0.5],
    "sensor.cameras": [{"position": [0.0, 0.4, 0.15]}],
    "sensor.map": {"enabled": True},
    "navigator.slack_band": 3e-4,
    "navigator.escape": True,
    "faults.stuck_sensor": {"tip": 2, "start": 1.0},
    "faults.biased_sensor": {"tip": 2, "vector": [0.005, 0.0, 0.0], "start": 1.0},
    "faults.stuck_tendon": {"index": 0, "start": 1.0},
    "faults.outlier_bursts": {"rate": 0.5, "length": 20},
    "goals[].duration": 2.0,
    "goals[].hold": 1.0,
    "goals[].circle": {"center": [0.0, 0.0, 0.27], "radius": 0.03, "period": 10.0},
    "obstacles[].waypoints": [[0.1, 0.0, 0.1]],
    "obstacles[].speed": 0.01,
    "obstacles[].sinusoid": {"amplitude": [0.02, 0.0, 0.0], "period": 4.0},
    "boxes": [{"center": [0.1, 0.0, 0.1], "half_extents": [0.01, 0.02, 0.03]}],
    "planes": [{"point": [-0.1, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]}],
    "capsules": [{"a": [0.1, -0.05, 0.1], "b": [0.1, 0.05, 0.1], "radius": 0.01}],
}


@dataclass(frozen=True)
class Table:
    """One table of the format: its heading, the key prefix in :data:`DESCRIPTIONS`, and how to
    reach it in a probe scenario (``probe``: a full scenario dict holding one such table;
    ``path``: keys/indices from the scenario root to the table)."""

    heading: str
    prefix: str
    probe: dict[str, Any]
    path: tuple[str | int, ...]


_OBSTACLE = {"center": [0.1, 0.0, 0.1], "radius": 0.02}
_CIRCLE_GOAL = {"circle": OPTIONAL_SAMPLES["goals[].circle"]}
_SINUSOID = {**_OBSTACLE, "sinusoid": OPTIONAL_SAMPLES["obstacles[].sinusoid"]}

TABLES: tuple[Table, ...] = (
    Table("Top level", "", MINIMAL, ()),
    Table("`[robot]`", "robot", MINIMAL, ("robot",)),
    Table("`[[robot.segment]]`", "robot.segment[]", {**MINIMAL, "robot": {"segment": [_SEGMENT]}}, ("robot", "segment", 0)),
    Table("`[initial]`", "initial", MINIMAL, ("initial",)),
    Table("`[sensor]`", "sensor", MINIMAL, ("sensor",)),
    Table("`[sensor.camera]`", "sensor.camera", {**MINIMAL, "sensor": {"camera": {}}}, ("sensor", "camera")),
    Table("`[sensor.map]`", "sensor.map", {**MINIMAL, "sensor": {"camera": {}, "map": {"enabled": True}}}, ("sensor", "map")),
    Table("`[estimator]`", "estimator", MINIMAL, ("estimator",)),
    Table("`[navigator]`", "navigator", MINIMAL, ("navigator",)),
    Table("`[estimator.health]`", "estimator.health", MINIMAL, ("estimator", "health")),
    Table("`[plant]`", "plant", MINIMAL, ("plant",)),
    Table("`[tracker]`", "tracker", MINIMAL, ("tracker",)),
    Table("`[faults]`", "faults", MINIMAL, ("faults",)),
    Table("`[[goals]]`", "goals[]", MINIMAL, ("goals", 0)),
    Table("`[[goals]]` `circle = {...}`", "goals[].circle", {"goals": [_CIRCLE_GOAL]}, ("goals", 0, "circle")),
    Table("`[[obstacles]]`", "obstacles[]", {**MINIMAL, "obstacles": [_OBSTACLE]}, ("obstacles", 0)),
    Table("`[[obstacles]]` `sinusoid = {...}`", "obstacles[].sinusoid", {**MINIMAL, "obstacles": [_SINUSOID]},
          ("obstacles", 0, "sinusoid")),
    Table("`[[boxes]]`", "boxes[]", {**MINIMAL, "boxes": OPTIONAL_SAMPLES["boxes"]}, ("boxes", 0)),
    Table("`[[planes]]`", "planes[]", {**MINIMAL, "planes": OPTIONAL_SAMPLES["planes"]}, ("planes", 0)),
    Table("`[[capsules]]`", "capsules[]", {**MINIMAL, "capsules": OPTIONAL_SAMPLES["capsules"]}, ("capsules", 0)),
)


def _key(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _get(d: Any, path: tuple[str | int, ...]) -> Any:
    for p in path:
        d = d[p]
    return d


def _parses(d: dict[str, Any]) -> dict[str, Any] | None:
    try:
        return cn.Scenario.from_dict(d).to_dict()
    except ValueError:
        return None


def _is_table(v: Any) -> bool:
    return isinstance(v, dict) or (isinstance(v, (list, tuple)) and bool(v) and isinstance(v[0], dict))


@dataclass(frozen=True)
class Row:
    key: str  # the key path, as in DESCRIPTIONS
    name: str  # the key within its table
    default: str  # the default shown, "required" or "(none)"
    description: str


def _show(v: Any) -> str:
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_show(x)}" for k, x in v.items()) + "}"
    return json.dumps(v)


def table_rows(table: Table) -> list[Row]:
    """The rows of one table: every key the parser writes for the probe (with its default, or
    "required" when the parser refuses the probe without it), then the described optional keys
    it leaves out."""
    parsed = _parses(table.probe)
    if parsed is None:
        raise ValueError(f"probe of {table.heading} is not a valid scenario")
    here = _get(parsed, table.path)
    try:
        given = _get(table.probe, table.path)
    except (KeyError, IndexError):  # a table the probe leaves out entirely: all defaults
        given = {}
    rows: list[Row] = []
    for name, value in here.items():
        if not table.prefix and (_is_table(value) or name in ("goals", "obstacles")):
            continue  # tables have their own sections
        key = _key(table.prefix, name)
        if _is_table(value) and key in DESCRIPTIONS and key not in OPTIONAL_SAMPLES:
            continue  # an inline table described in its own section (e.g. goals[].circle)
        if _is_table(value) and any(t.prefix == key for t in TABLES):
            continue  # a sub-table with its own section (e.g. estimator.health)
        if isinstance(given, dict) and name in given:
            reduced = copy.deepcopy(table.probe)
            del _get(reduced, table.path)[name]
            back = _parses(reduced)
            if back is None:
                default = "required"
                for alt, sample in OPTIONAL_SAMPLES.items():  # required unless a sibling stands in
                    owner, _, alt_name = alt.rpartition(".")
                    if owner == table.prefix:
                        trial = copy.deepcopy(reduced)
                        _get(trial, table.path)[alt_name] = copy.deepcopy(sample)
                        if _parses(trial) is not None:
                            default = f"one of `{name}`, `{alt_name}`"
                            break
            else:
                try:
                    inner = _get(back, table.path)
                except (KeyError, IndexError):
                    # The parser leaves the table out at its defaults (`[sensor.map]` without
                    # `enabled`): this switch's default is the one that leaves it out.
                    if not isinstance(value, bool):
                        raise
                    inner = {name: not value}
                default = _show(inner[name]) if name in inner else "(none)"
        else:
            default = _show(value)
        rows.append(Row(key, name, default, DESCRIPTIONS.get(key, "")))
    seen = {r.key for r in rows}
    for key in OPTIONAL_SAMPLES:
        owner, _, name = key.rpartition(".")
        if owner == table.prefix and key not in seen:
            rows.append(Row(key, name, "(none)", DESCRIPTIONS.get(key, "")))
    return rows


def all_rows() -> list[Row]:
    return [r for t in TABLES for r in table_rows(t)]


def _escape(text: str) -> str:
    return text.replace("|", "\\|")


HEADER = """\
# Scenario format

<!-- Generated by scripts/format_reference.py from the scenario schema: do not edit by hand.
     Edit the descriptions in that script and run it again (tests/test_scenario_format.py checks). -->

A scenario is a TOML file, or JSON / a Python dict with the same keys
(`continuum_nav.Scenario.from_toml`, `from_json`, `from_dict`; the CLI reads `.toml` and `.json`
files). Units are SI (m, rad, s); frames and tendon numbering are in [Conventions](design.md).
Every key below is optional unless marked *required*. Unknown keys are errors naming the key and
the expected ones, and every value is validated: errors name the key path, e.g.
`goals[1].circle.radius` (`continuum-nav validate FILE`, which also warns about goals out of reach
and obstacles that start in collision). Tables are read by key only (`robot = [2, 0.5]` is an
error, not 2 segments of 0.5 m). Counts are bounded (at most 100 segments), every gain, speed,
distance, time and noise scale is at most 1e6, and coordinates lie within +-1e6 m, so that a
scenario that validates also runs to finite numbers.

Only `[[goals]]` is needed; this is a whole scenario (the last section shows every default it
gets):

```toml
{minimal}
```

Any key can be overridden on the command line: `continuum-nav run SCENARIO --set KEY=VALUE`,
with dotted key paths as in the error messages, e.g. `--set navigator.gain=2` or
`--set 'goals[0].position=[0.05,0,0.25]'`.

"""


def _cell(default: str) -> str:
    if default == "required":
        return "*required*"
    if default.startswith("one of "):
        return f"*required*: {default}"
    return "-" if default == "(none)" else f"`{_escape(default)}`"


def render() -> str:
    """The whole page (Markdown)."""
    out = [HEADER.format(minimal=MINIMAL_TOML)]
    for table in TABLES:
        rows = table_rows(table)
        out.append(f"## {table.heading}\n\n")
        out.append("| key | default | description |\n| --- | --- | --- |\n")
        for r in rows:
            out.append(f"| `{r.name}` | {_cell(r.default)} | {_escape(r.description)} |\n")
        out.append("\n")
    full = cn.Scenario.from_toml(MINIMAL_TOML).to_toml()
    out.append("## Every default\n\n")
    out.append("The minimal scenario above as the parser completes it (`Scenario.to_toml()`):\n\n")
    out.append("```toml\n" + full.rstrip() + "\n```\n")
    return "".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when the committed page is out of date")
    ap.add_argument("--stdout", action="store_true", help="print the page instead of writing it")
    args = ap.parse_args(argv)
    text = render()
    if args.stdout:
        sys.stdout.write(text)
    elif args.check:
        if not PAGE.is_file() or PAGE.read_text() != text:
            print(f"{PAGE.relative_to(ROOT)} is out of date: run python scripts/format_reference.py", file=sys.stderr)
            return 1
    else:
        PAGE.write_text(text)
        print(f"wrote {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
