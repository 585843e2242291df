"""The Cosserat-rod plant (continuum_nav.physics, the `physics` extra): is the plant right, and does
the closed loop run on it through cn.simulate and the CLI.

Plant checks (small rods, few elements, short simulated times, so that the file runs in about a
minute on two cores):

* gravity off, small tendon tension: the segment bends into a constant-curvature arc; its bend
  angle is the one the tendon-length model (``cn.Robot.config`` of the deviations measured on the
  rod) gives, to 0.1 %, its curvature is uniform to 1 %, equals Rucker-Webster's
  ``tau d / (EI + tau d^2)`` to 1 %, and its tip lies on the model's tip to 1/(2M) + 1 % of the
  tip deflection (M elements per segment: the free end's discretisation);
* a cantilever under gravity sags ``w L^4 / (8 E I)`` (Euler-Bernoulli) to 2 %;
* with damping the energy of a released bent rod decays below 5 % in 0.5 s, never rising (and
  without damping it stays within 5 %).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import continuum_nav as cn

pytest.importorskip("elastica", reason="the physics extra (pip install 'continuum-nav[physics]'); .ci/run installs it")

import elastica as ea  # noqa: E402

from continuum_nav.physics import CosseratPlant, PlantParams  # noqa: E402
from continuum_nav.physics.rod import RobotSimulator, build_rod, geometry, stable_time_step  # noqa: E402
from continuum_nav.cli import app  # noqa: E402

E_SOFT = 2e6  # [Pa] the material of the closed-loop runs (see README "Physics plant")

# A short Cosserat run: the default robot reaching for a goal past a sphere.
PLANT = {"model": "cosserat", "youngs_modulus": E_SOFT, "elements_per_segment": 5, "tension_gain": 5e4,
         "damping": 5.0, "gravity": True, "max_tension": 50.0}


def _segment_plant(**kw) -> tuple[cn.Robot, CosseratPlant]:
    robot = cn.Robot.uniform(segments=1, length=0.1, tendon_offset=0.01, radius=0.012)
    params = PlantParams(youngs_modulus=E_SOFT, elements_per_segment=10, gravity=False, settle_time=0.0, **kw)
    return robot, CosseratPlant(robot, params)


def test_small_tension_bends_a_constant_curvature_arc_matching_the_tendon_length_model():
    robot, plant = _segment_plant(damping=60.0, tension_gain=2e4, max_tension=5.0)
    plant.controller.q_ref = np.array([-0.0008, 0.0004, 0.0004])  # commanded: bend toward +x
    plant.advance(0.6)
    q = plant.q_measured()
    kappa, phi, s = robot.config(q)[0]
    theta_model = kappa * s
    d = plant.rod.director_collection
    # Bend angle of the rod: rotation of the last element against the clamped first one.
    theta_rod = np.arccos(np.clip(d[2, :, -1] @ d[2, :, 0], -1, 1))
    assert theta_rod > 0.005  # it bent
    assert abs(theta_rod - theta_model) < 1e-3 * theta_rod
    assert abs(phi) < 1e-3  # toward tendon 0, +x
    # Uniform curvature: turning angle per Voronoi length at every interior node.
    t3 = d[2].T
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", t3[1:], t3[:-1]), -1, 1))
    k_local = turn / plant.rod.rest_voronoi_lengths
    assert np.ptp(k_local) < 0.01 * k_local.mean()
    # Rucker-Webster: straight routing gives kappa = tau d / (EI + tau d^2).
    tau = plant.tensions()
    ei = E_SOFT * np.pi * 0.012**4 / 4
    moment = np.linalg.norm(sum(tau[j] * 0.01 * np.array([np.cos(2 * np.pi * j / 3), np.sin(2 * np.pi * j / 3)]) for j in range(3)))
    assert abs(k_local.mean() - moment / (ei + tau.sum() * 0.01**2)) < 0.01 * k_local.mean()
    # The tip lies where the constant-curvature model of the measured deviations puts it, up to
    # the free end's discretisation: on the staggered grid the last half element (1/(2M) of the
    # segment) carries no bend, so the tip deflects 1/(2M) more for the same bend angle.
    tip, tip_model = plant.tips()[0], robot.tips(q)[0]
    m = plant.geo.elements_per_segment
    assert np.linalg.norm(tip - tip_model) < (0.5 / m + 0.01) * np.hypot(tip[0], tip[1])


def test_cantilever_sags_as_euler_bernoulli_says():
    # A 0.1 m rod of radius 5 mm clamped at the base, gravity across it (along -x): small sag.
    e_mod, rho, r, length = 1e7, 1100.0, 0.005, 0.1
    geo = geometry([{"length": length, "tendon_offset": 0.003, "radius": r}], 0.0, 20)
    rod = build_rod(geo, e_mod, 0.5, rho)
    dt = stable_time_step(geo, e_mod, rho, 0.5)
    sim = RobotSimulator()
    sim.append(rod)
    sim.constrain(rod).using(ea.FixedConstraint, constrained_position_idx=(0, 1), constrained_director_idx=(0,))
    sim.add_forcing_to(rod).using(ea.GravityForces, acc_gravity=np.array([-9.80665, 0.0, 0.0]))
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=150.0, time_step=dt)
    sim.finalize()
    stepper = ea.PositionVerlet()
    t = np.float64(0.0)
    for _ in range(int(0.25 / dt)):
        t = stepper.step(sim, t, dt)
    w = rho * 9.80665 * np.pi * r**2
    ei = e_mod * np.pi * r**4 / 4
    expected = w * length**4 / (8 * ei)
    sag = -rod.position_collection[0, -1]
    assert abs(sag - expected) < 0.02 * expected, (sag, expected)
    assert np.abs(rod.velocity_collection).max() < 1e-4  # settled: a static sag


@pytest.mark.parametrize("damping", [0.0, 8.0])
def test_energy_of_a_released_rod_decays_with_damping_and_is_kept_without(damping):
    robot = cn.Robot.uniform(segments=1, length=0.1, tendon_offset=0.01, radius=0.012)
    params = PlantParams(youngs_modulus=E_SOFT, elements_per_segment=10, gravity=False, settle_time=0.0,
                         damping=damping, tension_gain=0.0)  # slack tendons: released
    plant = CosseratPlant(robot, params, q0=np.array([-0.004, 0.002, 0.002]))  # starts bent, at rest
    energies = [plant.energy()]
    for _ in range(25):
        plant.advance(0.02)
        energies.append(plant.energy())
    e = np.array(energies)
    assert e[0] > 1e-4  # the bent rod holds elastic energy [J]
    if damping > 0:
        assert e[-1] < 0.05 * e[0]
        # Sampled every 20 ms: never above the previous sample by more than rounding.
        assert np.all(np.diff(e) < 1e-3 * e[0])
    else:  # the symplectic stepper's energy oscillates by ~3 % at this time step, no drift
        assert np.all(np.abs(e - e[0]) < 0.05 * e[0])


def _short(duration=2.0, obstacles=None, method="magnetic", **plant):
    d = cn.scenarios.get("paper-fig11-10").to_dict()
    d["duration"] = duration
    d["navigator"]["method"] = method
    if method == "guarded":
        d["navigator"]["profile"] = "project"
    d["estimator"]["process_noise"] = 1e-8
    d["plant"] = {**PLANT, **plant}
    if obstacles is not None:
        d["obstacles"] = obstacles
    return cn.Scenario.from_dict(d)


def test_simulate_runs_the_cosserat_loop_with_the_rust_metrics():
    sc = _short()
    r = cn.simulate(sc, seed=3)
    rust_keys = set(cn.simulate(cn.scenarios.get("paper-fig11-10")).metrics)
    assert rust_keys <= set(r.metrics)
    m = r.metrics
    assert m["plant"] == "cosserat" and m["seed"] == 3 and m["ticks"] == 201
    n_t = r.n_ticks
    assert r.q_true.shape == (n_t, 9) and r.tips_true.shape == (n_t, 3, 3) and r.spheres.shape == (n_t, 1, 4)
    # q_true is measured on the rod: it starts near the scenario's initial deviations, sagged.
    assert np.abs(r.q_true[0] - np.asarray(sc.to_dict()["initial"]["q"])).max() < 3e-3
    # The tip sensors read the rod's segment ends with the scenario's 1 mm noise.
    err = (r.measurements - r.tips_true).reshape(-1)
    assert 0.7e-3 < err.std() < 1.3e-3
    # The navigator moved the rod toward the goal and the estimate followed it.
    assert r.tip_error[-1] < r.tip_error[0] - 0.01
    assert m["ready_time"] is not None and m["tip_rmse"] < 3e-3
    assert m["plant_us_per_tick"] > 0 and m["rod_steps_per_tick"] >= 10
    assert np.isfinite(r.clearance).all() and m["collided"] is False


def test_a_sphere_driven_through_the_rod_collides_physically():
    # method "none", goal at the start tip: nothing avoids; the sphere sweeps through segment 2.
    hit = [{"center": [0.08, 0.0, 0.15], "radius": 0.02, "waypoints": [[-0.08, 0.0, 0.15]], "speed": 0.1}]
    r = cn.simulate(_short(duration=1.2, obstacles=hit, method="none"))
    free = cn.simulate(_short(duration=1.2, obstacles=[], method="none"))
    m = r.metrics
    assert m["collided"] is True and m["min_clearance"] < 0
    # Contact is force, not a ghost: the rod is pushed aside (the sphere passes x = 0 at 0.8 s).
    k = int(0.8 / 0.01)
    push = np.linalg.norm(r.tips_true[k, 1] - free.tips_true[k, 1])
    assert push > 0.005
    # ... and a stiff contact keeps the sphere from passing through the 12 mm rod unopposed.
    assert -m["min_clearance"] < 0.012


def test_the_default_navigator_shapes_and_faults_run_on_the_rod():
    """Every scenario feature on the physical plant: the default navigator, a slab through the body
    (a collision judged on the rod's real centreline), a biased tip sensor."""
    d = _short(duration=0.5).to_dict()
    d["navigator"].update(method="guarded", profile="project")
    d["boxes"] = [{"center": [0.0, 0.0, 0.15], "half_extents": [0.05, 0.05, 0.005]}]
    d["faults"] = {"biased_sensor": {"tip": 2, "vector": [0.01, 0.0, 0.0], "start": 0.2}}
    r = cn.simulate(cn.Scenario.from_dict(d))
    m = r.metrics
    assert m["method"] == "guarded" and m["plant"] == "cosserat"
    assert m["collided"] and m["min_clearance"] < -0.005
    assert m["shape_error_max"] is not None and m["shape_error_max"] > 0


def test_cli_runs_a_cosserat_scenario(tmp_path):
    path = tmp_path / "cosserat.toml"
    sc = _short(duration=0.4)
    path.write_text(sc.to_toml())
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--quiet", "--no-mcap"])
    assert res.exit_code == 0, res.stdout + res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["plant"] == "cosserat" and metrics["ticks"] == 41


def test_bad_plant_setting_is_named():
    with pytest.raises(ValueError, match="plant: unknown setting 'stiffnes'"):
        PlantParams.from_scenario({"model": "cosserat"}, stiffnes=1.0)
    with pytest.raises(ValueError, match="plant.contact_stiffness"):
        PlantParams.from_scenario({"model": "cosserat"}, contact_stiffness=-1.0)


def test_missing_pyelastica_says_how_to_install_it():
    code = (
        "import sys; sys.modules['elastica'] = None\n"
        "import continuum_nav as cn\n"
        "d = cn.scenarios.get('paper-fig11-10').to_dict(); d['plant'] = {'model': 'cosserat'}\n"
        "try:\n    cn.simulate(cn.Scenario.from_dict(d))\n"
        "except ImportError as e:\n    print('IMPORT-ERROR', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    assert "IMPORT-ERROR" in out and "pip install 'continuum-nav[physics]'" in out
