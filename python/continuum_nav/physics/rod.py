"""Rod construction: the robot's N segments as one PyElastica Cosserat rod, clamped at the base.

The backbone of all N segments is a single rod of ``N * elements_per_segment`` elements (segment i
is elements ``[i*M, (i+1)*M)``, ending at node ``(i+1)*M``), straight along +z with the material
frame d1 = +x, d2 = +y, d3 = +z: the project's frame conventions (docs/design.md), so a tendon at
material angle ``t_j`` sits where the constant-curvature model puts it. Each segment keeps its own
length and radius; the material (E, nu, density) is uniform.

The clamp: element 0 is held fixed (nodes 0 and 1 and its director) and is centred on the base,
from z = -h to z = +h (h half its length), so that the robot starts at the element's centre. On
PyElastica's staggered grid the direction of an element is the tangent at its centre; a clamped
element whose lower node sat on the base would clamp the tangent half an element above the base,
which turns the whole rod by half a node's bend angle against the constant-curvature model (a
first-order discretisation error, ~4 mm at the tip of a 0.3 m rod at 10 elements per segment).
Segment 0 therefore has elements of length ``L_0 / (M - 1/2)``; the others ``L_i / M``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import elastica as ea


class RobotSimulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping, ea.Contact):
    """The PyElastica system collection of one robot and its obstacle spheres."""


@dataclass(frozen=True)
class RodGeometry:
    """Where the segments lie on the rod.

    Attributes:
        n_segments: N.
        elements_per_segment: M.
        lengths: (N,) nominal segment lengths L_i [m].
        offsets: (N,) tendon offsets d_i [m].
        radii: (N,) rod radii [m] (the contact and clearance radius).
        segment_nodes: (N+1,) node index of each segment boundary (0, M, 2M, ..., NM).
    """

    n_segments: int
    elements_per_segment: int
    lengths: np.ndarray
    offsets: np.ndarray
    radii: np.ndarray
    segment_nodes: np.ndarray

    @property
    def base_half(self) -> float:
        """h: half the length of the clamped element 0, the part of it inside the robot [m]."""
        return 0.5 * self.lengths[0] / (self.elements_per_segment - 0.5)

    @property
    def n_elements(self) -> int:
        return self.n_segments * self.elements_per_segment

    def node_sigma(self) -> np.ndarray:
        """(n+1,) body coordinate sigma of every node (segment index + fraction of its length);
        node 0 lies below the base (sigma < 0), the base is the centre of element 0."""
        m = self.elements_per_segment
        k = np.arange(self.n_elements + 1, dtype=float)
        return np.where(k <= m, (k - 0.5) / (m - 0.5), k / m)

    def node_z(self) -> np.ndarray:
        """(n+1,) node heights of the straight rod [m]."""
        sig = self.node_sigma()
        seg = np.clip(np.floor(sig).astype(int), 0, self.n_segments - 1)
        starts = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])
        return starts[seg] + (sig - seg) * self.lengths[seg]

    def element_radii(self) -> np.ndarray:
        return np.repeat(self.radii, self.elements_per_segment)


def geometry(robot_segments: list[dict[str, Any]], rod_radius: float, elements_per_segment: int) -> RodGeometry:
    """The rod layout of a robot (``cn.Robot.segments``); ``rod_radius`` 0 = each body radius."""
    n = len(robot_segments)
    lengths = np.array([s["length"] for s in robot_segments], dtype=float)
    offsets = np.array([s["tendon_offset"] for s in robot_segments], dtype=float)
    radii = np.array([rod_radius if rod_radius > 0 else s["radius"] for s in robot_segments], dtype=float)
    m = int(elements_per_segment)
    return RodGeometry(n, m, lengths, offsets, radii, np.arange(n + 1) * m)


def build_rod(geo: RodGeometry, youngs_modulus: float, poisson_ratio: float, density: float) -> ea.CosseratRod:
    """The straight, unstressed rod of ``geo`` (nodes along +z from the origin)."""
    position = np.zeros((3, geo.n_elements + 1))
    position[2] = geo.node_z()
    directors = np.zeros((3, 3, geo.n_elements))
    directors[0, 0] = 1.0  # d1 = x
    directors[1, 1] = 1.0  # d2 = y
    directors[2, 2] = 1.0  # d3 = z
    shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
    return ea.CosseratRod.straight_rod(
        geo.n_elements,
        position[:, 0].copy(),
        np.array([0.0, 0.0, 1.0]),
        np.array([1.0, 0.0, 0.0]),
        float(position[2, -1] - position[2, 0]),
        geo.element_radii(),  # type: ignore[arg-type]  # per-element radii: PyElastica takes arrays
        density,
        youngs_modulus=youngs_modulus,
        shear_modulus=shear_modulus,
        position=position,
        directors=directors,
    )


def stable_time_step(geo: RodGeometry, youngs_modulus: float, density: float, safety: float = 0.3) -> float:
    """An explicit time step [s] for the rod: ``safety`` times the time an axial wave needs to
    cross the shortest element (``dx / sqrt(E / rho)``), the binding limit of the symplectic
    PositionVerlet stepper for these slender rods."""
    dx = float(np.min(np.diff(geo.node_z())))
    return safety * dx / np.sqrt(youngs_modulus / density)
