"""The Cosserat rod as a plant of the one closed loop (``cn.Session``).

The loop itself, its sensors, the tracker, the supervisor, the metrics and the recorded arrays are
the Rust session's, exactly as on the constant-curvature plant; this module only adapts the
PyElastica rod (:class:`CosseratPlant`) to the session's plant protocol: ``q()`` (the tendon
deviations measured on the rod's shape), ``backbone(sigmas)`` (the rod's real centreline),
``tips()`` (its real segment ends), ``advance(u, dt)`` (the rates go to the tendon-length
controller and the rod is integrated over dt) and ``metrics()``. A tick crosses the FFI here, and
only here: the rod steps in Python/numba.

Extra metrics of this plant: ``plant_us_per_tick`` (wall time of the rod per tick),
``rod_steps_per_tick`` and ``max_tension`` [N]; the session adds, for every physical plant,
``shape_error_rms`` / ``shape_error_max`` (rod tips against the constant-curvature tips of the
measured q: the model mismatch the estimator faces) and ``body_error_p99`` / ``body_error_max``
(largest distance of the estimated backbone from the rod's, per tick after convergence).
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

from .._core import Scenario, Session, SimResult
from ..world import spheres_at
from .plant import CosseratPlant, PlantParams

__all__ = ["RodPlant", "simulate_cosserat"]


def _mover(o: dict[str, Any]) -> Callable[[float], np.ndarray]:
    """The centre [m] of obstacle ``o`` (an ``[[obstacles]]`` entry) at scenario time t [s]."""
    return lambda t: spheres_at([o], t)[0, :3]


class RodPlant:
    """The PyElastica rod of ``scenario`` (its ``[plant]`` table, obstacles and initial state) as a
    session plant.

    Args:
        scenario: a validated :class:`continuum_nav.Scenario`.
        **settings: :class:`PlantParams` settings not in the scenario schema
            (``contact_stiffness``, ``contact_damping``, ``time_step_safety``, ``settle_time``).
    """

    name = "cosserat"

    def __init__(self, scenario: Scenario, **settings: Any) -> None:
        sc = scenario.to_dict()
        robot = scenario.robot()
        params = PlantParams.from_scenario(sc.get("plant", {}), **settings)
        obstacles = sc.get("obstacles", [])
        q0 = np.asarray(sc.get("initial", {}).get("q") or np.zeros(robot.n_tendons), dtype=float)
        movers = [(float(o["radius"]), _mover(o)) for o in obstacles]
        self.rod = CosseratPlant(robot, params, q0, movers)
        self._wall = 0.0
        self._ticks = 0
        self._steps = 0
        self._max_tension = 0.0

    def q(self) -> np.ndarray:
        """(3N,) tendon deviations measured on the rod [m]."""
        return self.rod.q_measured()

    def backbone(self, sigmas: np.ndarray) -> np.ndarray:
        """(M, 3) the rod's centreline at body coordinates ``sigmas`` [m]."""
        return self.rod.backbone(sigmas)

    def tips(self) -> np.ndarray:
        """(N, 3) the rod's real segment ends [m]."""
        return self.rod.tips()

    def advance(self, u: np.ndarray, dt: float) -> None:
        """Tendon rates ``u`` (3N,) [m/s] to the controller, then the rod over ``dt`` [s]."""
        t0 = time.perf_counter()
        self.rod.command(u)
        self.rod.advance(dt)
        self._wall += time.perf_counter() - t0
        self._ticks += 1
        self._steps = self.rod.steps_per(dt)
        self._max_tension = max(self._max_tension, float(self.rod.tensions().max()))

    def metrics(self) -> dict[str, float]:
        """The rod's own figures: cost per tick [us], rod steps per tick, largest tension [N]."""
        return {"plant_us_per_tick": 1e6 * self._wall / max(self._ticks, 1),
                "rod_steps_per_tick": float(self._steps), "max_tension": self._max_tension}


def simulate_cosserat(scenario: Scenario, method: str | None = None, seed: int | None = None, *,
                      record: bool = True, **settings: Any) -> SimResult:
    """Runs ``scenario`` on the Cosserat plant through the one closed loop.

    Args:
        scenario: a validated :class:`continuum_nav.Scenario` (its ``[plant]`` table sets the rod).
        method: "guarded", "electric", "magnetic" or "none"; default: the scenario's.
        seed: noise seed; default: the scenario's.
        record: keep every per-tick array.
        **settings: extra :class:`PlantParams` settings (see :class:`RodPlant`).

    Returns:
        The Rust-built :class:`continuum_nav.SimResult`, judged on the rod's real body.
    """
    session = Session(scenario, method=method, seed=seed, record=record, plant=RodPlant(scenario, **settings))
    return session.run()
