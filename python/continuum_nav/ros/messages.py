"""Conversions between ROS 2 messages and numpy arrays (SI units: m, m/s; frame ``world``).

Every function here is pure: messages in, arrays out (or the reverse); no node, no logging. The
parsers raise :class:`Malformed` with a short ``kind`` (used to log each kind of problem once)
and a one-line reason. Point clouds are decoded with ``numpy.frombuffer`` on the message's byte
buffer (no per-point Python loop); pose arrays and marker arrays hold a handful of entries (N
segment tips, K spheres), so those loop over their entries.
"""

from __future__ import annotations

import array
from typing import Any, Iterable, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PointStamped, Pose, PoseArray
from sensor_msgs.msg import JointState, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

__all__ = [
    "Malformed",
    "backbone_markers",
    "cloud_from_points",
    "diagnostics",
    "float64_array",
    "goal_from_point",
    "joint_names",
    "joint_state",
    "point_stamped",
    "points_from_cloud",
    "pose_array",
    "positions_from_pose_array",
    "segment_poses",
    "sphere_markers",
    "spheres_from_markers",
    "stamp_from_seconds",
    "stamp_or_none",
    "stamp_to_seconds",
]

#: Segment colours (base first), as in the MCAP logs and the figures: red, green, blue, ...
_SEGMENT_RGB = ((0.84, 0.15, 0.16), (0.17, 0.63, 0.17), (0.12, 0.47, 0.71), (1.0, 0.5, 0.05),
                (0.58, 0.4, 0.74), (0.55, 0.34, 0.29))

_FLOAT32 = PointField.FLOAT32
_PF_DTYPES = {PointField.INT8: "i1", PointField.UINT8: "u1", PointField.INT16: "i2", PointField.UINT16: "u2",
              PointField.INT32: "i4", PointField.UINT32: "u4", PointField.FLOAT32: "f4", PointField.FLOAT64: "f8"}


class Malformed(ValueError):
    """A message that cannot be used. ``kind`` names the kind of problem (for log-once)."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind


# ------------------------------------------------------------------------------------------ time


def stamp_to_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds (float)."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def stamp_or_none(stamp: Time) -> float | None:
    """A header stamp in seconds, None when it is unset (zero: the receiver's clock stands in)."""
    return stamp_to_seconds(stamp) if (stamp.sec or stamp.nanosec) else None


def stamp_from_seconds(t: float) -> Time:
    """Seconds (>= 0) -> builtin_interfaces/Time."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _check_frame(frame_id: str, expected: str, what: str) -> None:
    if frame_id.lstrip("/") != expected:
        raise Malformed("frame", f"{what}: frame_id {frame_id!r}, expected {expected!r}")


# ------------------------------------------------------------------------------------ tip poses


def positions_from_pose_array(msg: PoseArray, n: int, frame: str = "world") -> np.ndarray:
    """The N tip readings of a ``tip_sensors`` message: (N, 3) positions [m], base to end; a NaN
    coordinate makes its row a missing reading (the whole row becomes NaN).

    Raises:
        Malformed: kind ``frame`` (frame_id not ``frame``), ``count`` (not N poses) or ``nan``
            (no usable reading at all).
    """
    _check_frame(msg.header.frame_id, frame, "tip_sensors")
    if len(msg.poses) != n:
        raise Malformed("count", f"tip_sensors: {len(msg.poses)} poses, expected {n} (one per segment tip)")
    y = np.array([(p.position.x, p.position.y, p.position.z) for p in msg.poses], dtype=np.float64).reshape(n, 3)
    bad = ~np.isfinite(y).all(axis=1)
    if bad.all():
        raise Malformed("nan", "tip_sensors: every reading is NaN")
    y[bad] = np.nan
    return y


def pose_array(positions: np.ndarray, stamp: Time, frame: str = "world") -> PoseArray:
    """(N, 3) positions [m] (NaN rows allowed) -> PoseArray with identity orientations."""
    msg = PoseArray()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    poses = []
    for x, y, z in np.asarray(positions, dtype=np.float64).tolist():
        p = Pose()
        p.position.x, p.position.y, p.position.z = x, y, z
        poses.append(p)
    msg.poses = poses
    return msg


# ------------------------------------------------------------------------------------- spheres


def spheres_from_markers(msg: MarkerArray, frame: str = "world") -> tuple[list[tuple[str, int]], np.ndarray, float | None]:
    """An ``obstacles/spheres`` MarkerArray -> (keys, (K, 4) rows x, y, z, r [m], stamp [s] or None).

    A marker's key is ``(ns, id)``: its identity for velocity tracking. ADD SPHERE markers are
    obstacles (pose.position = centre, scale.x = diameter); DELETEALL and DELETE markers carry no
    obstacle (the array is a full snapshot: an empty one clears them all).

    Raises:
        Malformed: kind ``frame``, ``marker type`` (an ADD marker that is not a SPHERE) or
            ``sphere`` (a non-finite centre or a non-positive diameter).
    """
    keys: list[tuple[str, int]] = []
    rows: list[tuple[float, float, float, float]] = []
    stamp: float | None = None
    for m in msg.markers:
        if m.action != Marker.ADD:
            continue
        _check_frame(m.header.frame_id, frame, "obstacles/spheres")
        if m.type != Marker.SPHERE:
            raise Malformed("marker type", f"obstacles/spheres: marker {m.ns}/{m.id} has type {m.type}, expected SPHERE ({Marker.SPHERE})")
        p = m.pose.position
        row = (p.x, p.y, p.z, 0.5 * m.scale.x)
        if not (np.isfinite(row).all() and row[3] > 0.0):
            raise Malformed("sphere", f"obstacles/spheres: marker {m.ns}/{m.id} has centre {row[:3]} and diameter {m.scale.x}")
        keys.append((m.ns, int(m.id)))
        rows.append(row)
        if stamp is None:
            stamp = stamp_or_none(m.header.stamp)
    return keys, np.array(rows, dtype=np.float64).reshape(-1, 4), stamp


def sphere_markers(spheres: np.ndarray, stamp: Time, frame: str = "world", ns: str = "obstacles",
                   ids: Iterable[int] | None = None) -> MarkerArray:
    """(K, 4) spheres -> a MarkerArray: a DELETEALL first (so that vanished spheres go), then one
    SPHERE per row, id = row index (or ``ids``), scale = diameter, translucent grey."""
    out = MarkerArray()
    clear = Marker()
    clear.header.stamp = stamp
    clear.header.frame_id = frame
    clear.ns = ns
    clear.action = Marker.DELETEALL
    markers = [clear]
    spheres = np.asarray(spheres, dtype=np.float64).reshape(-1, 4)
    id_list = list(ids) if ids is not None else list(range(len(spheres)))
    for mid, (x, y, z, r) in zip(id_list, spheres.tolist()):
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame
        m.ns = ns
        m.id = int(mid)
        m.type = Marker.SPHERE
        m.action = Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 2.0 * r
        m.color = ColorRGBA(r=0.5, g=0.5, b=0.5, a=0.6)
        markers.append(m)
    out.markers = markers
    return out


# -------------------------------------------------------------------------------- point clouds


def points_from_cloud(msg: PointCloud2, frame: str = "world") -> np.ndarray:
    """An ``obstacles/points`` PointCloud2 -> (M, 3) float64 points [m]; points with a NaN or
    infinite coordinate (a non-dense cloud's holes) are dropped. Decoded in one
    ``numpy.frombuffer`` over the whole buffer (any point_step, row_step padding, endianness).

    Raises:
        Malformed: kind ``frame``, ``cloud`` (no float32 x, y, z fields, or a buffer too short) or
            ``cloud layout`` (a field that does not fit in ``point_step``). Coordinates beyond the
            core's range are left for ``PointCloud`` to reject (its bound is the one source).
    """
    _check_frame(msg.header.frame_id, frame, "obstacles/points")
    n = int(msg.width) * int(msg.height)
    if n == 0:
        return np.zeros((0, 3))
    fields = {f.name: f for f in msg.fields}
    if not all(k in fields and fields[k].datatype == _FLOAT32 and fields[k].count == 1 for k in "xyz"):
        have = ", ".join(f"{f.name}:{f.datatype}" for f in msg.fields) or "none"
        raise Malformed("cloud", f"obstacles/points: expected float32 x, y, z fields, got {have}")
    step = int(msg.point_step)
    # Each of x, y, z must lie inside a point (a field past point_step would read the next point,
    # and numpy refuses such a record layout with an error of its own).
    for k in "xyz":
        off = int(fields[k].offset)
        if off < 0 or off + 4 > step:
            raise Malformed("cloud layout", f"obstacles/points: field {k} at offset {off} does not fit in a "
                                            f"{step}-byte point (point_step)")
    row = int(msg.row_step) or step * int(msg.width)
    buf = memoryview(msg.data).cast("B")
    if step < 12 or row < step * int(msg.width) or len(buf) < row * (int(msg.height) - 1) + step * int(msg.width):
        raise Malformed("cloud", f"obstacles/points: {len(buf)} bytes for {msg.width}x{msg.height} points of "
                                 f"{step} bytes (row_step {msg.row_step})")
    end = ">" if msg.is_bigendian else "<"
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": [end + "f4"] * 3,
                      "offsets": [fields[k].offset for k in "xyz"], "itemsize": step})
    if row == step * int(msg.width):
        rec = np.frombuffer(buf, dtype=dtype, count=n)
    else:  # padded rows: view the buffer as rows, then take the points of each
        raw = np.frombuffer(buf, dtype=np.uint8)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(int(msg.height), step * int(msg.width)), strides=(row, 1),
                                               writeable=False)
        rec = np.ascontiguousarray(rows).view(dtype).reshape(-1)
    pts = np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)
    return pts[np.isfinite(pts).all(axis=1)]


def cloud_from_points(points: np.ndarray, stamp: Time, frame: str = "world") -> PointCloud2:
    """(M, 3) points [m] -> an unorganised, dense PointCloud2 of float32 x, y, z (12-byte points)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3), dtype="<f4")
    msg = PointCloud2()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.height = 1
    msg.width = int(pts.shape[0])
    msg.fields = [PointField(name=k, offset=4 * i, datatype=_FLOAT32, count=1) for i, k in enumerate("xyz")]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * msg.width
    msg.is_dense = True
    msg.data = pts.tobytes()
    return msg


# ----------------------------------------------------------------------------------------- goal


def goal_from_point(msg: PointStamped, frame: str = "world") -> tuple[np.ndarray, float | None]:
    """A ``goal`` PointStamped -> ((3,) position [m], stamp [s] or None when unstamped).

    Raises:
        Malformed: kind ``frame`` or ``goal`` (a non-finite coordinate).
    """
    _check_frame(msg.header.frame_id, frame, "goal")
    g = np.array([msg.point.x, msg.point.y, msg.point.z], dtype=np.float64)
    if not np.isfinite(g).all():
        raise Malformed("goal", f"goal: non-finite position {g.tolist()}")
    return g, stamp_or_none(msg.header.stamp)


def point_stamped(p: Sequence[float] | np.ndarray, stamp: Time, frame: str = "world") -> PointStamped:
    msg = PointStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.point = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
    return msg


# ------------------------------------------------------------------------------------- tendons


def joint_names(n_segments: int) -> list[str]:
    """``seg{i}_tendon{j}``, 0-based, in the order of q (3 per segment)."""
    return [f"seg{i}_tendon{j}" for i in range(n_segments) for j in range(3)]


def _doubles(v: np.ndarray) -> array.array:
    a = array.array("d")
    a.frombytes(np.ascontiguousarray(v, dtype=np.float64).tobytes())
    return a


def joint_state(names: list[str], position: np.ndarray, velocity: np.ndarray, stamp: Time) -> JointState:
    """A ``tendon_rates`` message: position = tendon deviations [m], velocity = rates [m/s]."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = names
    msg.position = _doubles(position)
    msg.velocity = _doubles(velocity)
    return msg


def float64_array(values: np.ndarray, label: str = "tendon_rates") -> Float64MultiArray:
    """(3N,) values -> a Float64MultiArray with one dimension named ``label`` (for drivers that
    take a plain array: ``tendon_rates/array`` carries the rates [m/s] in joint order)."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=int(v.size), stride=int(v.size))]
    msg.data = _doubles(v)
    return msg


# ------------------------------------------------------------------------------------ backbone


def _quaternions(rot: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotation matrices -> (M, 4) unit quaternions x, y, z, w (Shepperd's method,
    vectorised: the largest of w, x, y, z is computed first, so no branch divides by ~0)."""
    r = np.asarray(rot, dtype=np.float64).reshape(-1, 3, 3)
    t = np.stack([r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2], r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    k = t.argmax(axis=1)
    out = np.empty((len(r), 4))
    for case in range(4):
        m = k == case
        if not m.any():
            continue
        a = r[m]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + t[m, 0])
            q = [(a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 1, 0] - a[:, 0, 1]) / s, 0.25 * s]
        elif case == 1:
            s = 2.0 * np.sqrt(1.0 + 2.0 * t[m, 1] - t[m, 0])
            q = [0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 2, 1] - a[:, 1, 2]) / s]
        elif case == 2:
            s = 2.0 * np.sqrt(1.0 + 2.0 * t[m, 2] - t[m, 0])
            q = [(a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s, (a[:, 1, 2] + a[:, 2, 1]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + 2.0 * t[m, 3] - t[m, 0])
            q = [(a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s, (a[:, 1, 0] - a[:, 0, 1]) / s]
        out[m] = np.stack(q, axis=1)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def segment_poses(poses: np.ndarray, stamp: Time, frame: str = "world") -> PoseArray:
    """(N, 4, 4) homogeneous segment-tip poses (``Robot.pose(q, [1, ..., N])``) -> a PoseArray,
    base to end: position [m] and orientation of each segment's tip frame in ``frame`` (the
    shape as TF would carry it, base -> segment tips, for installs without tf2_msgs)."""
    h = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    quat = _quaternions(h[:, :3, :3])
    msg = PoseArray()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    out = []
    for (x, y, z), (qx, qy, qz, qw) in zip(h[:, :3, 3].tolist(), quat.tolist()):
        p = Pose()
        p.position.x, p.position.y, p.position.z = x, y, z
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
        out.append(p)
    msg.poses = out
    return msg


def backbone_markers(points: np.ndarray, radii: np.ndarray, stamp: Time, frame: str = "world",
                     ns: str = "backbone", active: int | None = None, alpha: float = 1.0) -> MarkerArray:
    """Backbone polyline -> one LINE_STRIP per segment (id = segment, width = body diameter).

    Args:
        points: (N*P + 1, 3) backbone points [m] (``Robot.backbone(q, points_per_segment=P)``).
        radii: (N,) body radii [m].
        active: segments to draw (the rest are sent as DELETE markers); default all.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(radii)
    per = (len(pts) - 1) // n
    out = MarkerArray()
    markers = []
    for i in range(n):
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame
        m.ns = ns
        m.id = i
        m.type = Marker.LINE_STRIP
        if active is not None and i >= active:
            m.action = Marker.DELETE
            markers.append(m)
            continue
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = float(2.0 * radii[i])
        r, g, b = _SEGMENT_RGB[i % len(_SEGMENT_RGB)]
        m.color = ColorRGBA(r=r, g=g, b=b, a=alpha)
        m.points = [Point(x=x, y=y, z=z) for x, y, z in pts[i * per:(i + 1) * per + 1].tolist()]
        markers.append(m)
    out.markers = markers
    return out


# ---------------------------------------------------------------------------------- diagnostics


def diagnostics(values: dict[str, Any], stamp: Time, level: bytes, message: str,
                name: str = "continuum_nav: navigator") -> DiagnosticArray:
    """One DiagnosticStatus (hardware_id ``continuum_nav``) with ``values`` as key/value strings
    (booleans as ``true``/``false``, floats in SI units with repr precision)."""
    st = DiagnosticStatus()
    st.level = level  # DiagnosticStatus.OK / WARN / ERROR (bytes)
    st.name = name
    st.message = message
    st.hardware_id = "continuum_nav"

    def text(v: Any) -> str:
        if isinstance(v, (bool, np.bool_)):
            return "true" if v else "false"
        if isinstance(v, float):
            return repr(v)
        return str(v)

    st.values = [KeyValue(key=k, value=text(v)) for k, v in values.items()]
    out = DiagnosticArray()
    out.header.stamp = stamp
    out.status = [st]
    return out
