"""The Cosserat-rod tendon-driven plant: the rod, its tendons and controller, gravity, damping,
and the obstacle spheres it can touch (PyElastica's rod-sphere contact).

Slow path: PyElastica integrates the rod with an explicit symplectic stepper (PositionVerlet) at
a time step set by the axial wave speed (:func:`.rod.stable_time_step`), tens to hundreds of rod
steps per control tick, in Python/numba. The estimator and the navigator stay in Rust.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

import elastica as ea

from .controller import TendonActuation, TendonController
from .rod import RobotSimulator, RodGeometry, build_rod, geometry, stable_time_step
from .tendons import segment_lengths, tendon_edge_lengths, tendon_layout

GRAVITY = 9.80665  #: [m/s^2], along -z


@dataclass
class PlantParams:
    """Material, actuation and integration settings of the Cosserat plant.

    The first block are the scenario's ``[plant]`` keys; the rest are settings of this module
    (keyword arguments of :func:`continuum_nav.physics.simulate_cosserat`).

    Attributes:
        youngs_modulus: E [Pa].
        poisson_ratio: nu (shear modulus E / (2 (1 + nu))).
        density: [kg/m^3].
        rod_radius: [m]; 0: each segment's body radius.
        damping: uniform linear damping constant [1/s] (PyElastica AnalyticalLinearDamper).
        gravity: gravity along -z.
        elements_per_segment: rod elements per segment.
        tension_gain: proportional gain of the tendon-length controller [N/m].
        max_tension: largest tendon tension [N].
        contact_stiffness: rod-sphere contact spring constant [N/m] (per element).
        contact_damping: rod-sphere contact damping [N s/m].
        time_step_safety: rod time step as a fraction of the axial-wave crossing time of an element.
        settle_time: time [s] the rod is held at the initial tendon state before t = 0.
    """

    youngs_modulus: float = 1e7
    poisson_ratio: float = 0.5
    density: float = 1100.0
    rod_radius: float = 0.0
    damping: float = 2.0
    gravity: bool = True
    elements_per_segment: int = 20
    tension_gain: float = 2000.0
    max_tension: float = 50.0
    contact_stiffness: float = 2e4
    contact_damping: float = 10.0
    time_step_safety: float = 0.5
    settle_time: float = 1.0

    @classmethod
    def from_scenario(cls, plant: dict[str, Any], **extra: Any) -> "PlantParams":
        """From a scenario's ``[plant]`` dict plus keyword settings (a bad name is an error)."""
        keys = {f for f in cls.__dataclass_fields__}
        kw = {k: v for k, v in plant.items() if k != "model"}
        for k in list(kw) + list(extra):
            if k not in keys:
                raise ValueError(f"plant: unknown setting {k!r}; expected one of {sorted(keys)}")
        kw.update(extra)
        p = cls(**kw)
        p.validate()
        return p

    def validate(self) -> None:
        for name in ("youngs_modulus", "density", "max_tension", "contact_stiffness", "time_step_safety"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"plant.{name}: expected a positive finite number, got {v}")
        for name in ("rod_radius", "damping", "tension_gain", "contact_damping", "settle_time"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"plant.{name}: expected a non-negative finite number, got {v}")
        if not 0.0 <= self.poisson_ratio <= 0.5:
            raise ValueError(f"plant.poisson_ratio: expected a number in [0, 0.5], got {self.poisson_ratio}")
        if int(self.elements_per_segment) < 2:
            raise ValueError(f"plant.elements_per_segment: expected a count >= 2, got {self.elements_per_segment}")


class PrescribedMotion(ea.ConstraintBase):
    """Moves an obstacle sphere along ``center_at(t)`` whatever the contact forces on it."""

    def __init__(self, center_at: Callable[[float], np.ndarray], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.center_at = center_at

    def constrain_values(self, system, time) -> None:  # noqa: ANN001 (PyElastica API)
        system.position_collection[:, 0] = self.center_at(float(time))

    def constrain_rates(self, system, time) -> None:  # noqa: ANN001
        h = 1e-4
        system.velocity_collection[:, 0] = (self.center_at(float(time) + h) - self.center_at(float(time) - h)) / (2 * h)
        system.omega_collection[:, 0] = 0.0


def cc_shape(robot, q: np.ndarray, geo: RodGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Node positions (3, n+1) and element directors (3, 3, n) of the constant-curvature shape of
    ``q`` (``robot`` a ``cn.Robot``): the rod's initial shape."""
    sig_nodes = geo.node_sigma()
    pos = np.zeros((3, geo.n_elements + 1))
    pos[:, 1:] = robot.position(q, sig_nodes[1:]).T
    pos[2, 0] = -geo.base_half  # below the base, on the clamped element
    sig_el = np.maximum(0.5 * (sig_nodes[1:] + sig_nodes[:-1]), 0.0)
    poses = robot.pose(q, sig_el)  # (n, 4, 4): columns of R are d1, d2, d3 in the world
    directors = np.transpose(poses[:, :3, :3], (2, 1, 0)).copy()  # rows d1, d2, d3
    return pos, directors


class CosseratPlant:
    """A tendon-driven robot as one clamped Cosserat rod.

    Args:
        robot: the ``cn.Robot`` (segment lengths, offsets, body radii, tendon limits).
        params: :class:`PlantParams`.
        q0: (3N,) initial tendon deviations: the rod starts in their constant-curvature shape and
            is held there for ``params.settle_time`` (so it settles under gravity) before t = 0.
        obstacles: per sphere ``(radius, center_at)``, ``center_at(t)`` its centre at scenario time t.
    """

    def __init__(self, robot, params: PlantParams, q0: np.ndarray | None = None,
                 obstacles: list[tuple[float, Callable[[float], np.ndarray]]] | None = None) -> None:
        self.robot = robot
        self.params = params
        self.geo = geometry(robot.segments, params.rod_radius, int(params.elements_per_segment))
        n3 = robot.n_tendons
        q0 = np.zeros(n3) if q0 is None else np.asarray(q0, dtype=float)
        self.rod = build_rod(self.geo, params.youngs_modulus, params.poisson_ratio, params.density)
        if np.any(q0 != 0.0):
            pos, dirs = cc_shape(robot, q0, self.geo)
            self.rod.position_collection[:] = pos
            self.rod.director_collection[:] = dirs
        self.dt = stable_time_step(self.geo, params.youngs_modulus, params.density, params.time_step_safety)
        self.angles, self.offsets, self.ends = tendon_layout(self.geo.n_segments, self.geo.elements_per_segment, self.geo.offsets)
        # Measuring paths: tendon j of segment i's line (angle, offset) through the whole rod.
        self._through_ends = np.full_like(self.ends, self.geo.n_elements)
        self._segment_of = np.repeat(np.arange(self.geo.n_segments), 3)
        self.controller = TendonController(self.geo.lengths, self.geo.offsets, robot.tendon_limits, q0,
                                           params.tension_gain, params.max_tension)
        self.t0 = float(params.settle_time)  # plant time of scenario time 0
        self.time = 0.0  # plant time [s]

        sim = RobotSimulator()
        sim.append(self.rod)
        sim.constrain(self.rod).using(ea.FixedConstraint, constrained_position_idx=(0, 1), constrained_director_idx=(0,))
        sim.add_forcing_to(self.rod).using(TendonActuation, controller=self.controller, angles=self.angles,
                                           offsets=self.offsets, ends=self.ends)
        if params.gravity:
            sim.add_forcing_to(self.rod).using(ea.GravityForces, acc_gravity=np.array([0.0, 0.0, -GRAVITY]))
        if params.damping > 0:
            sim.dampen(self.rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=params.damping, time_step=self.dt)
        self.spheres: list[ea.Sphere] = []
        for radius, center_at in obstacles or []:
            def at(t: float, f=center_at) -> np.ndarray:
                return np.asarray(f(max(t - self.t0, 0.0)), dtype=float)

            sph = ea.Sphere(at(0.0), float(radius), 1000.0)
            sim.append(sph)
            sim.constrain(sph).using(PrescribedMotion, center_at=at)
            sim.detect_contact_between(self.rod, sph).using(ea.RodSphereContact, k=params.contact_stiffness, nu=params.contact_damping)
            self.spheres.append(sph)
        sim.finalize()
        self.sim = sim
        self.stepper = ea.PositionVerlet()
        self.steps = 0
        if self.t0 > 0:
            self.advance(self.t0)

    @property
    def scenario_time(self) -> float:
        return self.time - self.t0

    def advance(self, duration: float) -> None:
        """Integrates the rod over ``duration`` [s] (whole rod steps of at most ``self.dt``)."""
        n = self.steps_per(duration)
        h = duration / n
        t = np.float64(self.time)
        for _ in range(n):
            t = self.stepper.step(self.sim, t, h)
        self.steps += n
        self.time = float(self.time + duration)
        if not np.all(np.isfinite(self.rod.position_collection)):
            raise FloatingPointError(
                f"Cosserat plant diverged at t = {self.scenario_time:.3f} s; lower plant.time_step_safety "
                f"(now {self.params.time_step_safety}) or plant.contact_stiffness")

    def steps_per(self, duration: float) -> int:
        """Rod time steps that :meth:`advance` takes for ``duration`` [s]."""
        return max(int(np.ceil(duration / self.dt - 1e-9)), 1)

    def command(self, u: np.ndarray) -> None:
        """Tendon rates u (3N,) [m/s] from now on (integrated into commanded deviations)."""
        self.controller.command(u, self.time)

    # ---- readouts of the real rod -------------------------------------------------------------

    def nodes(self) -> np.ndarray:
        """(n+1, 3) centreline node positions [m]."""
        return self.rod.position_collection.T.copy()

    def tips(self) -> np.ndarray:
        """(N, 3) the segments' real end positions [m]."""
        return self.rod.position_collection[:, self.geo.segment_nodes[1:]].T.copy()

    def q_measured(self) -> np.ndarray:
        """(3N,) tendon deviations measured on the rod: the length within segment i of the line at
        segment i's offset and angle 2*pi*j/3 (:func:`.tendons.segment_lengths`) minus L_i; the
        state the estimator estimates."""
        edges = tendon_edge_lengths(self.rod.position_collection, self.rod.director_collection,
                                    self.angles, self.offsets, self._through_ends)
        per = segment_lengths(edges, self._segment_of, self.geo.elements_per_segment, self.rod.rest_lengths)
        return per - np.repeat(self.geo.lengths, 3)

    def backbone(self, sigmas: np.ndarray) -> np.ndarray:
        """(M, 3) centreline points at body coordinates ``sigmas`` (segment index + fraction of the
        segment's rest length), linear between nodes."""
        x = self.rod.position_collection
        s = np.clip(np.asarray(sigmas, dtype=float), 0.0, self.geo.n_segments)
        sig = self.geo.node_sigma()
        return np.stack([np.interp(s, sig, x[c]) for c in range(3)], axis=1)

    def radius_at(self, sigmas: np.ndarray) -> np.ndarray:
        seg = np.minimum(np.floor(np.asarray(sigmas)).astype(int), self.geo.n_segments - 1)
        return self.geo.radii[seg]

    def clearance(self, spheres: np.ndarray) -> float:
        """Min over the rod of (centreline distance to a sphere surface) - rod radius [m], exact on
        the polyline of the nodes; +inf without spheres."""
        if len(spheres) == 0:
            return float("inf")
        x = self.rod.position_collection.T.copy()
        x[0] = 0.5 * (x[0] + x[1])  # the robot starts at the clamped element's centre
        a, b = x[:-1], x[1:]
        ab = b - a
        rad = self.geo.element_radii()
        best = np.inf
        for s in spheres:
            c = s[:3]
            w = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            d = np.linalg.norm(a + w[:, None] * ab - c, axis=1) - rad - s[3]
            best = min(best, float(d.min()))
        return best

    def tensions(self) -> np.ndarray:
        """(3N,) current tendon tensions [N]."""
        return self.controller.tensions.copy()

    def energy(self) -> float:
        """Kinetic + elastic energy of the rod [J] (translational, rotational, bending, shear)."""
        r = self.rod
        return float(r.compute_translational_energy() + r.compute_rotational_energy()
                     + r.compute_bending_energy() + r.compute_shear_energy())
