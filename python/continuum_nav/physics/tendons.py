"""Tendon paths and tendon loads on a discrete Cosserat rod (numba kernels).

The model is the tendon-robot Cosserat model of D. C. Rucker and R. J. Webster III, "Statics and
dynamics of continuum robots with general tendon routing and external loading", IEEE Trans.
Robotics 27(6):1033-1044, 2011. A frictionless tendon under tension ``tau`` that runs along the
rod at the body-frame offset ``r`` (here constant: straight routing parallel to the backbone) is
a string; its equilibrium gives the load it puts on the rod:

* a distributed force ``f = tau * d(t_hat)/ds`` (``t_hat`` the tendon's unit tangent in the world
  frame) and the distributed couple ``(R r) x f`` along the route (R-W eqs. 12-13), and
* at the termination the point force ``F = -tau * t_hat(l)`` and point couple ``(R r) x F``
  (R-W eq. 16); at the base the tendon leaves through the fixed base (no load on the rod).

Discretised on PyElastica's staggered grid so that the loads are exactly the gradient of the
discrete tendon length (``-tau * dl/dx``: a conservative load, so a tendon that is a spring keeps
the closed loop passive): the tendon is the polyline through the vertices ``V_k = c_k + r_k`` at
the element centres ``c_k`` (``r_k`` the element's world offset ``d (cos t d1 + sin t d2)``), from
the centre of the clamped element 0 (the base) to ``V_end = x_e + r_{e-1}`` at its termination
node e. A vertex takes the kink force ``F = tau * (t_out - t_in)`` of the polyline (the discrete
``tau * dt_hat/ds``; ``t_out = 0`` at the end: the point force ``-tau * t_hat(l)``); an element
centre passes half of F to each of its two nodes and the couple ``r_k x F`` to its element (in the
element's material frame, as PyElastica expects).

Shapes: positions (3, n+1), directors (3, 3, n) with rows d1, d2, d3 (PyElastica's layout),
forces (3, n+1) world frame, torques (3, n) material frame. Units: m, N, N m.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _vertices(positions, directors, angle, offset, end):
    """Tendon vertices (3, end+1) and element offsets (3, end) of a tendon ending at node ``end``."""
    ca = np.cos(angle)
    sa = np.sin(angle)
    r = np.empty((3, end))
    v = np.empty((3, end + 1))
    for k in range(end):
        for c in range(3):
            r[c, k] = offset * (ca * directors[0, c, k] + sa * directors[1, c, k])
            v[c, k] = 0.5 * (positions[c, k] + positions[c, k + 1]) + r[c, k]
    for c in range(3):
        v[c, end] = positions[c, end] + r[c, end - 1]
    return v, r


@njit(cache=True)
def tendon_edge_lengths(positions, directors, angles, offsets, ends):
    """Lengths of the tendon polylines' edges.

    Args:
        positions: (3, n+1) node positions [m].
        directors: (3, 3, n) element directors.
        angles: (T,) tendon angles in the material (d1, d2) plane [rad].
        offsets: (T,) tendon offsets from the backbone [m].
        ends: (T,) termination node of each tendon (int).

    Returns:
        (T, n) edge lengths [m]; edge k runs from element k's vertex to element k+1's (or to the
        termination vertex), zero past a tendon's end.
    """
    n_t = angles.shape[0]
    out = np.zeros((n_t, directors.shape[2]))
    for t in range(n_t):
        e = ends[t]
        v, _ = _vertices(positions, directors, angles[t], offsets[t], e)
        for k in range(e):
            s = 0.0
            for c in range(3):
                dv = v[c, k + 1] - v[c, k]
                s += dv * dv
            out[t, k] = np.sqrt(s)
    return out


@njit(cache=True)
def _add_torque(directors, torques, el, r, f):
    """torques[:, el] += Q_el (r x f): a world couple in element el's material frame."""
    c0 = r[1] * f[2] - r[2] * f[1]
    c1 = r[2] * f[0] - r[0] * f[2]
    c2 = r[0] * f[1] - r[1] * f[0]
    for a in range(3):
        torques[a, el] += directors[a, 0, el] * c0 + directors[a, 1, el] * c1 + directors[a, 2, el] * c2


@njit(cache=True)
def apply_tendon_loads(positions, directors, angles, offsets, ends, tensions, forces, torques):
    """Adds the Rucker-Webster tendon loads of every tendon to ``forces`` and ``torques``.

    Args:
        positions, directors, angles, offsets, ends: as :func:`tendon_edge_lengths`.
        tensions: (T,) tendon tensions [N] (>= 0).
        forces: (3, n+1) external node forces [N], world frame; added to in place.
        torques: (3, n) external element torques [N m], material frame; added to in place.
    """
    n_t = angles.shape[0]
    for t in range(n_t):
        tau = tensions[t]
        if tau == 0.0:
            continue
        e = ends[t]
        v, r = _vertices(positions, directors, angles[t], offsets[t], e)
        tang = np.empty((3, e))
        for k in range(e):
            s = 0.0
            for c in range(3):
                tang[c, k] = v[c, k + 1] - v[c, k]
                s += tang[c, k] * tang[c, k]
            s = np.sqrt(s)
            for c in range(3):
                tang[c, k] /= s
        f = np.empty(3)
        for k in range(e + 1):
            for c in range(3):
                t_out = tang[c, k] if k < e else 0.0
                t_in = tang[c, k - 1] if k > 0 else 0.0
                f[c] = tau * (t_out - t_in)
            if k < e:  # element centre: half to each node, couple to the element
                for c in range(3):
                    forces[c, k] += 0.5 * f[c]
                    forces[c, k + 1] += 0.5 * f[c]
                _add_torque(directors, torques, k, r[:, k], f)
            else:  # termination vertex on node e, offset by the last element's directors
                for c in range(3):
                    forces[c, e] += f[c]
                _add_torque(directors, torques, e - 1, r[:, e - 1], f)


def segment_lengths(edges: np.ndarray, segments: np.ndarray, elements_per_segment: int, rest_lengths: np.ndarray) -> np.ndarray:
    """(T,) length within segment ``segments[t]`` of path t [m], from the edge lengths (T, n) of
    paths that run through the whole rod (``ends`` = n).

    Edge k joins the centres of elements k and k+1 across node k+1; it is split at the node in
    the ratio of the two elements' rest half-lengths, so that the bend at a segment boundary is
    shared by the two segments as a polygon's corner is by the arcs on either side of it.
    """
    m = int(elements_per_segment)
    n = edges.shape[1]
    before = np.ones(n)  # part of edge k before node k+1 (the last edge ends on the last node)
    before[:-1] = rest_lengths[:-1] / (rest_lengths[:-1] + rest_lengths[1:])
    out = np.empty(edges.shape[0])
    for t in range(edges.shape[0]):
        a, b = int(segments[t]) * m, (int(segments[t]) + 1) * m  # nodes a..b
        total = edges[t, a:b - 1].sum() + before[b - 1] * edges[t, b - 1]
        if a > 0:
            total += (1.0 - before[a - 1]) * edges[t, a - 1]
        out[t] = total
    return out


def tendon_layout(n_segments: int, elements_per_segment: int, offsets: np.ndarray):
    """Angles, offsets and termination nodes of the 3N tendons, in the order of ``q``.

    Tendon j of segment i sits at angle ``2*pi*j/3`` in the material frame, at segment i's
    offset, and runs from the base through segments 0..i to the end node of segment i.

    Returns:
        (angles (3N,), offsets (3N,), ends (3N,) int64).
    """
    angles = np.tile(2.0 * np.pi * np.arange(3) / 3.0, n_segments)
    offs = np.repeat(np.asarray(offsets, dtype=float), 3)
    ends = np.repeat((np.arange(n_segments) + 1) * elements_per_segment, 3).astype(np.int64)
    return angles, offs, ends
