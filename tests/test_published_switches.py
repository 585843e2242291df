"""What stays on under ``navigator.profile = "published"`` and the switch for each
(docs/reproduction.md "What stays on under published"): the health monitor's switch turns every
flag off, and a figure's scenario with every switch off runs the chapter's loop alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav import simulation

ROOT = Path(__file__).resolve().parents[1]

#: Every addition a published run keeps, switched off (the list in docs/reproduction.md).
ALL_OFF = {
    "navigator": {"safe_mode": False, "max_tip_speed": 1e3, "feedforward": False},
    "estimator": {"outlier_gate": 0.0, "health": {"enabled": False}},
    "tracker": {"memory": 0.0},
}


def _frozen_sensor_health(health: dict | None) -> dict:
    """The default EKF on a robot sweeping its tendons once ready, 1 mm tip noise; the end tip
    sensor repeats one reading from tick 300 on (a frozen sensor). The health report at the end."""
    robot = cn.Robot.uniform()
    rng = np.random.default_rng(5)
    ekf = cn.MultistageEKF(robot, measurement_noise=1e-6, health=health)
    truth, u = np.zeros(9), np.zeros(9)
    frozen = None
    for t in range(420):
        y = np.asarray(robot.tips(truth)) + rng.normal(0, 1e-3, (3, 3))
        if t >= 300:
            frozen = y[2].copy() if frozen is None else frozen
            y[2] = frozen
        ekf.step(u, y)
        u = 3e-3 * np.array([1.0, -0.5, -0.5] * 3) * np.cos(0.01 * t + np.arange(9)) if ekf.ready else np.zeros(9)
        truth += 0.01 * u
    return {"health": ekf.health, "healthy": ekf.healthy, "trusted": ekf.trusted}


def test_the_health_switch_leaves_the_estimate_trusted_whatever_the_readings_do():
    on = _frozen_sensor_health(None)
    assert on["health"]["flags"]["stuck_sensor"] and not on["trusted"], on
    off = _frozen_sensor_health({"enabled": False})
    assert not any(off["health"]["flags"].values()) and not any(off["health"]["counts"].values()), off
    assert off["healthy"] and off["trusted"] and off["health"]["config"]["enabled"] is False, off


@pytest.mark.parametrize("value", ["no", 1, None])
def test_the_health_switch_takes_a_bool_only_from_every_entry_point(value):
    """The EKF's health dict (pythonize alone would read a truthy string as true) and the
    scenario's [estimator.health] table both name the key."""
    with pytest.raises(TypeError, match=r"health\.enabled: expected a boolean"):
        cn.MultistageEKF(cn.Robot.uniform(), measurement_noise=1e-6, health={"enabled": value})
    d = cn.Scenario.from_file(ROOT / "scenarios" / "paper-fig11-10.toml").to_dict()
    d["estimator"]["health"]["enabled"] = value
    with pytest.raises((TypeError, ValueError), match=r"health\.enabled"):
        cn.Scenario.from_dict(d)


def _published(name: str, off: bool) -> cn.Scenario:
    d = cn.Scenario.from_file(ROOT / "scenarios" / f"{name}.toml").to_dict()
    if off:
        for table, keys in ALL_OFF.items():
            d[table] = {**(d.get(table) or {}), **{k: ({**(d.get(table) or {}).get(k, {}), **v} if isinstance(v, dict) else v) for k, v in keys.items()}}
    return cn.Scenario.from_dict(d)


@pytest.mark.parametrize("name", ["paper-fig11-8", "paper-fig11-10"])
def test_a_figure_with_every_addition_off_runs_the_chapters_loop_alone(name: str):
    """Once the estimate is ready the navigator commands every tick (no safe mode, no flag), the
    goal is reached and the sphere avoided, as with the additions on."""
    sc = _published(name, off=True)
    assert sc.to_dict()["estimator"]["health"]["enabled"] is False
    r = simulation.simulate(sc, seed=0, record=True)
    ready = np.asarray(r.ready, dtype=bool)
    k0 = int(np.argmax(ready))
    assert ready[k0:].all(), "ready latched off"
    assert np.asarray(r.healthy, dtype=bool).all()
    assert (np.asarray(r.mode)[k0 + 1:] == 0).all(), "safe mode after the estimate was ready"
    base = simulation.simulate(_published(name, off=False), seed=0)
    assert r.metrics["reached"] and base.metrics["reached"], (r, base)
    assert not r.metrics["collided"] and not base.metrics["collided"], (r, base)
