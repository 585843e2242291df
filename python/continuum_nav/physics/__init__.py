"""Cosserat-rod tendon-driven plant (optional extra ``physics``: PyElastica + numba).

``cn.simulate(scenario)`` runs this plant when the scenario's ``[plant]`` table says
``model = "cosserat"``: the robot is one clamped Cosserat rod (PyElastica: bending, twist,
stretch, shear, gravity, damping) driven by 3 tendons per segment through the tendon loads of
Rucker and Webster (2011), a tendon-length controller turns the navigator's tendon rates into
tensions, tip trackers read the rod's real segment ends and obstacle spheres touch the rod through
PyElastica's rod-sphere contact. The closed loop (sensors, estimator, navigator, metrics) is the Rust
session of every plant; the rod steps in Python/numba between control ticks, so this is the slow path (milliseconds per tick, against
microseconds for the constant-curvature plant).

Modules: :mod:`.rod` (construction), :mod:`.tendons` (tendon paths and loads, numba),
:mod:`.controller` (tendon-length controller, PyElastica forcing), :mod:`.plant` (the plant,
contact, readouts), :mod:`.loop` (the rod as a plant of the Rust ``Session``: the loop, sensors and
metrics are the ones of every plant).
"""

from __future__ import annotations

try:
    import elastica  # noqa: F401
    import numba  # noqa: F401
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "the Cosserat plant (plant.model = \"cosserat\") needs PyElastica: pip install 'continuum-nav[physics]'"
    ) from exc

from .loop import RodPlant, simulate_cosserat
from .plant import CosseratPlant, PlantParams

__all__ = ["CosseratPlant", "PlantParams", "RodPlant", "simulate_cosserat"]
