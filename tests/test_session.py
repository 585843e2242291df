"""One closed loop for every world: the Rust session run by ``cn.simulate``, stepped from Python,
stepped by the live view and split in two by the ROS 2 sim world and ``cn.Controller`` gives the
same run where the plant is the same; every scenario feature reaches every driver."""

from __future__ import annotations

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav.bench import generate
from continuum_nav.bench.registry import names as family_names
from continuum_nav.ros.world import World
from continuum_nav.view.live import LiveLoop

KEYS = ("collided", "reached", "held", "success", "min_clearance", "final_tip_error", "ticks", "tip_rmse",
        "path_length", "goals_reached", "hold_ticks", "retreat_ticks", "filtered_ticks", "rejected_readings")


#: What a world judges without the estimator (its controller runs elsewhere).
PLANT_KEYS = ("collided", "reached", "held", "success", "min_clearance", "final_tip_error", "ticks", "path_length",
              "goals_reached", "max_length_change")


def _same(m: dict, ref: dict, what: str, keys: tuple[str, ...] = KEYS) -> None:
    for k in keys:
        assert m[k] == ref[k], f"{what}: {k} {m[k]} != {ref[k]}"


def _stepped(sc: cn.Scenario) -> cn.SimResult:
    s = cn.Session(sc)
    while s.step():
        pass
    return s.result()


def _split(sc: cn.Scenario) -> dict:
    """The ROS 2 sim node's world closed in-process by the controller half."""
    w, ctrl = World(sc), cn.Controller(sc)
    while not w.finished:
        o = w.session.observe()
        seen = [cn.Spheres(o["spheres"]), cn.PointCloud(o["points"])] if len(o["points"]) else cn.Spheres(o["spheres"])
        u, _ = ctrl.tick(o["readings"], seen, o["goal"], o["goal_velocity"])
        w.apply(u)
    return w.metrics()


def _cases() -> list[tuple[str, cn.Scenario]]:
    out = [(n, cn.scenarios.get(n)) for n in cn.scenarios.names() if cn.scenarios.get(n).plant == "constant-curvature"]
    # 5 cases of every benchmark family; a seed no table and no tuning run used
    for fam in family_names():
        for i, case in enumerate(generate(fam, 5, seed=90_517)):
            out.append((f"{fam}/{i}", cn.Scenario.from_dict(case)))
    return out


CASES = _cases()


@pytest.mark.parametrize("name,sc", CASES, ids=[c[0] for c in CASES])
def test_every_driver_runs_the_same_loop(name: str, sc: cn.Scenario) -> None:
    ref = cn.simulate(sc)
    stepped = _stepped(sc)
    _same(stepped.metrics, ref.metrics, "Session.step")
    np.testing.assert_array_equal(stepped.q_true, ref.q_true)
    np.testing.assert_array_equal(stepped.commands, ref.commands)
    if (sc.to_dict().get("sensor") or {}).get("map", {}).get("enabled"):
        # refused with one line, not run differently (the map's motion has no ROS topic)
        from continuum_nav.ros.world import MAP_REFUSED

        with pytest.raises(ValueError, match="^sensor.map: the camera map is not carried over ROS") as e:
            World(sc)
        assert str(e.value) == MAP_REFUSED and "\n" not in MAP_REFUSED
        return
    _same(_split(sc), ref.metrics, "ROS world + Controller", PLANT_KEYS)


@pytest.mark.parametrize("name", ["paper-fig11-10", "cluttered-points", "sinusoid-crossing"])
def test_the_live_view_runs_the_simulated_loop(name: str) -> None:
    sc = cn.scenarios.get(name)
    ref = cn.simulate(sc)
    loop = LiveLoop(sc)
    ticks = min(ref.n_ticks, loop.history.capacity)
    for chunk in (1, 7, 50, ticks - 58):  # chunks of any size
        loop.advance(chunk)
    t, clearance, tip_error, u = loop.history.arrays()
    n = ticks
    assert len(t) == n
    np.testing.assert_array_equal(clearance[:n], ref.clearance[:n])
    np.testing.assert_array_equal(u[:n], ref.commands[:n])
    np.testing.assert_array_equal(tip_error[:n], ref.tip_error[:n])


def _slab(name: str = "paper-fig11-8", method: str = "none") -> cn.Scenario:
    """A 10 mm slab through the straight body (no sphere near it)."""
    d = cn.scenarios.get(name).to_dict()
    d["obstacles"] = []
    d["boxes"] = [{"center": [0.0, 0.0, 0.15], "half_extents": [0.05, 0.05, 0.005]}]
    d["navigator"]["method"] = method
    d["duration"] = 0.5
    return cn.Scenario.from_dict(d)


def test_a_slab_through_the_body_is_a_collision_on_every_driver() -> None:
    sc = _slab()
    ref = cn.simulate(sc).metrics
    assert ref["collided"] and ref["min_clearance"] < -0.005
    assert _stepped(sc).metrics["collided"]
    assert _split(sc)["collided"]
    loop = LiveLoop(sc)
    loop.advance(10)
    assert loop.clearance == pytest.approx(ref["min_clearance"], abs=2e-3)


def test_faults_and_the_camera_reach_the_split_loop() -> None:
    d = cn.scenarios.get("paper-fig11-10").to_dict()
    d["faults"] = {"biased_sensor": {"tip": 2, "vector": [0.01, 0.0, 0.0], "start": 0.5}}
    d["sensor"]["camera"] = {"position": [0.3, 0.0, 0.2], "look_at": [0.0, 0.0, 0.15], "width": 40, "height": 30}
    sc = cn.Scenario.from_dict(d)
    ref = cn.simulate(sc).metrics
    _same(_split(sc), ref, "faults + camera", PLANT_KEYS)
    assert ref["health_biased_sensor"] > 0


def test_a_physical_plant_scenario_is_never_run_on_the_wrong_plant() -> None:
    d = cn.scenarios.get("paper-fig11-10").to_dict()
    d["plant"] = {"model": "cosserat"}
    sc = cn.Scenario.from_dict(d)
    with pytest.raises(ValueError, match="plant.model: 'cosserat'"):
        cn._core.simulate(sc)
    with pytest.raises(ValueError, match="plant.model"):
        cn.Session(sc)


class _Drifting:
    """A Python plant: the constant-curvature arcs, but its tendons creep by a fixed rate."""

    name = "drifting"

    def __init__(self, sc: cn.Scenario, creep: float) -> None:
        self.robot, self.creep = sc.robot(), creep
        self.qv = np.asarray(sc.to_dict()["initial"].get("q") or np.zeros(self.robot.n_tendons), dtype=float)

    def q(self) -> np.ndarray:
        return self.qv.copy()

    def backbone(self, sigmas: np.ndarray) -> np.ndarray:
        return np.asarray(self.robot.position(self.qv, sigmas))

    def tips(self) -> np.ndarray:
        return np.asarray(self.robot.tips(self.qv))

    def advance(self, u: np.ndarray, dt: float) -> None:
        self.qv = self.qv + dt * (np.asarray(u) + self.creep)

    def metrics(self) -> dict[str, float]:
        return {"creep": self.creep}


def test_a_python_plant_closes_the_same_loop() -> None:
    sc = cn.scenarios.get("paper-fig11-10")
    same = cn.Session(sc, plant=_Drifting(sc, 0.0)).run()
    ref = cn.simulate(sc)
    # the sampled body (20 points per segment) judges the clearance within a chord's sagitta
    assert abs(same.metrics["min_clearance"] - ref.metrics["min_clearance"]) < 1e-4
    assert same.metrics["reached"] == ref.metrics["reached"] and same.metrics["plant"] == "drifting"
    assert same.metrics["creep"] == 0.0 and same.metrics["shape_error_max"] < 1e-12
    drift = cn.Session(sc, plant=_Drifting(sc, 2e-4)).run()
    assert not np.array_equal(drift.q_true, ref.q_true)


def test_a_python_plant_error_surfaces_as_itself() -> None:
    class Broken(_Drifting):
        def advance(self, u: np.ndarray, dt: float) -> None:
            raise RuntimeError("rod diverged")

    sc = cn.scenarios.get("paper-fig11-10")
    s = cn.Session(sc, plant=Broken(sc, 0.0))
    with pytest.raises(RuntimeError, match="rod diverged"):
        s.step()

    class NaNs(_Drifting):
        def tips(self) -> np.ndarray:
            return np.full((3, 3), np.nan)

    with pytest.raises(ValueError, match="finite"):
        cn.Session(sc, plant=NaNs(sc, 0.0)).step()
    with pytest.raises(TypeError, match="advance"):
        cn.Session(sc, plant=object())


def test_one_definition_of_held_and_success() -> None:
    r = cn.simulate("paper-fig11-10")
    m = r.metrics
    assert m["held"] == (m["reached"] and m["final_tip_error"] < r.scenario.goal_tolerance)
    assert m["success"] == (m["held"] and not m["collided"])
    from continuum_nav.bench.runner import run_case

    row = run_case(r.scenario.to_dict(), "guarded")
    sim = cn.simulate(r.scenario, method="guarded").metrics
    assert (row["held"], row["success"]) == (sim["held"], sim["success"])
