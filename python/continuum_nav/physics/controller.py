"""The low-level tendon-length controller and the PyElastica forcing that applies its tensions.

The navigator commands tendon rates ``u`` (3N,) [m/s] once per control tick; the actuators
integrate them into commanded tendon deviations ``q_cmd`` (ramped within the tick, the motors
move at rate u, clamped to the tendon limits), the deviations of the constant-curvature model
(docs/design.md: ``q[3i+j]`` the deviation of tendon j of segment i from L_i). Tendon j of segment i
runs from the base through segments 0..i, so its commanded length is the sum over those segments
of the constant-curvature path lengths at its offset; its measured length is the length of its
path on the rod (:func:`continuum_nav.physics.tendons.tendon_edge_lengths`).

Tension of each tendon, every rod time step (a fast inner loop, as on a motor drive):

    tau = clip(gain * (l_measured - l_commanded), 0, max_tension)

that is, a tendon is a spring of stiffness ``gain`` (the drive's position stiffness in series
with the tendon's own) between its motor, at the commanded length, and the rod, and slack when
the rod holds it shorter than that. Each tension is the gradient of its own potential
``gain/2 * max(e, 0)^2``: the load is conservative and the closed loop passive whatever the gain.
(Variants that drop the common mode of a segment's three errors, or add integral action, are not
passive once tendons go slack, and flutter at high gain; they were tried and dropped.)

The price: the rod is nearly inextensible and its tendons only pull, so a segment's length
follows from the rod's compression under the tensions, not from the model's ``s = L + mean(q)``;
where the rod is longer than that, the antagonistic tendons pull too (co-contraction) and
compress it, and where it is shorter they go slack.
"""

from __future__ import annotations

import numpy as np

import elastica as ea

from .tendons import apply_tendon_loads, tendon_edge_lengths


class TendonController:
    """Commanded deviations and tensions of the 3N tendons.

    Args:
        lengths: (N,) nominal segment lengths L_i [m].
        offsets: (N,) tendon offsets d_i [m].
        limits: (3N, 2) tendon deviation limits [m] (``cn.Robot.tendon_limits``).
        q0: (3N,) initial commanded deviations [m].
        gain: tendon stiffness [N/m] (tension per metre of excess length).
        max_tension: largest tension [N].
    """

    def __init__(self, lengths, offsets, limits, q0, gain: float, max_tension: float) -> None:
        self.lengths = np.asarray(lengths, dtype=float)
        self.offsets = np.asarray(offsets, dtype=float)
        self.n = self.lengths.shape[0]
        self.limits = np.asarray(limits, dtype=float).reshape(3 * self.n, 2)
        self.gain = float(gain)
        self.max_tension = float(max_tension)
        self.q_ref = np.clip(np.asarray(q0, dtype=float), self.limits[:, 0], self.limits[:, 1])
        self.rate = np.zeros(3 * self.n)
        self.t_ref = 0.0
        self.tensions = np.zeros(3 * self.n)
        # ratio[i, m] = d_i / d_m: tendon of segment i through segment m (m <= i), else 0.
        self._ratio = np.tril(self.offsets[:, None] / self.offsets[None, :])
        self._through = np.tril(np.ones((self.n, self.n)))

    def command(self, u: np.ndarray, t: float) -> None:
        """New tendon rates u (3N,) [m/s] from time t on."""
        self.q_ref = self.q_commanded(t)
        self.rate = np.asarray(u, dtype=float).copy()
        self.t_ref = float(t)

    def q_commanded(self, t: float) -> np.ndarray:
        """(3N,) commanded deviations at time t [m]."""
        q = self.q_ref + (t - self.t_ref) * self.rate
        return np.clip(q, self.limits[:, 0], self.limits[:, 1])

    def commanded_lengths(self, t: float) -> np.ndarray:
        """(3N,) commanded total lengths of the tendons [m] (constant-curvature paths).

        Through segment m a tendon at offset d_i has length ``s_m - (d_i/d_m)(s_m - L_m - q_mj)``
        (the arc ``s (1 - kappa d cos(t_j - phi))`` rescaled to offset d_i), s_m = L_m + mean_j q_mj.
        """
        q = self.q_commanded(t).reshape(self.n, 3)
        s = self.lengths + q.mean(axis=1)
        bend = s[:, None] - self.lengths[:, None] - q  # (N, 3): s_m - L_m - q_mj
        total = self._through @ s[:, None] - self._ratio @ bend  # (N, 3)
        return total.reshape(-1)

    def update(self, measured_lengths: np.ndarray, t: float) -> np.ndarray:
        """Tensions (3N,) [N] for the measured total tendon lengths (3N,) [m] at time t."""
        e = measured_lengths - self.commanded_lengths(t)
        np.clip(self.gain * e, 0.0, self.max_tension, out=self.tensions)
        return self.tensions


class TendonActuation(ea.NoForces):
    """PyElastica forcing: measures the tendon lengths on the rod, asks the controller for
    tensions and applies the Rucker-Webster tendon loads (see :mod:`.tendons`)."""

    def __init__(self, controller: TendonController, angles, offsets, ends) -> None:
        super().__init__()
        self.controller = controller
        self.angles = np.ascontiguousarray(angles, dtype=np.float64)
        self.offsets = np.ascontiguousarray(offsets, dtype=np.float64)
        self.ends = np.ascontiguousarray(ends, dtype=np.int64)

    def apply_forces(self, system, time=np.float64(0.0)) -> None:  # noqa: ANN001 (PyElastica API)
        edges = tendon_edge_lengths(system.position_collection, system.director_collection, self.angles, self.offsets, self.ends)
        tensions = self.controller.update(edges.sum(axis=1), float(time))
        apply_tendon_loads(system.position_collection, system.director_collection, self.angles, self.offsets, self.ends,
                           tensions, system.external_forces, system.external_torques)
