"""MCAP recording of a run with ROS 2 messages (CDR), for Foxglove Studio, ``ros2 bag`` and the
``mcap`` tools.

Topics (headers in ``frame_id = "world"``, the design's world frame: base of segment 1, z up;
the ``/tf`` transforms name their parent frame):

==========================  ==================================  ==========================================
topic                       type                                content
==========================  ==================================  ==========================================
``/backbone/true``          visualization_msgs/msg/MarkerArray  one LINE_STRIP per segment (ns
                                                                ``backbone_true``, id = segment), width =
                                                                body diameter, red/green/blue (base first)
``/backbone/estimated``     visualization_msgs/msg/MarkerArray  the same for the estimate (ns
                                                                ``backbone_estimated``, thin, dark); a
                                                                segment not yet in the estimate is sent as
                                                                a DELETE marker
``/obstacles``              visualization_msgs/msg/MarkerArray  one SPHERE per obstacle (ns ``obstacles``,
                                                                id = sphere index, scale = diameter)
``/goal``                   visualization_msgs/msg/MarkerArray  one SPHERE at the active goal (ns ``goal``),
                                                                diameter = 2 * goal tolerance
``/tendons/true``           sensor_msgs/msg/JointState          ``position`` = true tendon deviations [m]
``/tendons/estimated``      sensor_msgs/msg/JointState          ``position`` = estimated deviations [m]
``/tendons/command``        sensor_msgs/msg/JointState          ``velocity`` = commanded rates [m/s]
                                                                (``position`` empty)
``/tip_sensor/seg{i}``      geometry_msgs/msg/PointStamped      reading of segment i's tip sensor [m];
                                                                ticks with a missing reading are skipped
``/clearance``              std_msgs/msg/Float64                body clearance [m] (true state); ticks
                                                                without an obstacle (inf) are skipped
``/tip_error``              std_msgs/msg/Float64                distance of the true tip to the goal [m]
``/tendon_rate/<joint>``    std_msgs/msg/Float64                commanded rate of one tendon [m/s]
                                                                (``<joint>`` = ``seg{i}_tendon{j}``)
``/tf``                     tf2_msgs/msg/TFMessage              the true segment end frames: ``base`` ->
                                                                ``seg0`` -> ``seg1`` -> ... (each frame
                                                                relative to the previous one; z along the
                                                                backbone tangent)
``/tf_static``              tf2_msgs/msg/TFMessage              ``world`` -> ``base`` (identity), once
==========================  ==================================  ==========================================

The Float64 topics are single numbers, what Foxglove's Plot panel graphs directly (message path
``/clearance.data``). The frames come from the Rust kinematics (``Robot.pose`` at the segment
ends, one call per written tick: the bindings have no call over many states for poses).
Each channel carries the QoS its publisher offers in its ``offered_qos_profiles`` metadata (the
key ``ros2 bag`` writes and its MCAP storage reads back on playback, :func:`offered_qos`):
reliable, keep-last; ``/tf_static`` transient-local (latched, as tf2's static broadcaster
offers it, so a late subscriber gets the world frame), every other topic volatile.
Joint names are ``seg{i}_tendon{j}`` (0-based). Log, publish and header times are the run's
``t`` in nanoseconds (a run starts at t = 0, i.e. the Unix epoch). With ``every = k`` only ticks
0, k, 2k, ... are written: ``ceil(T / k)`` messages per topic (fewer for the tip sensors and
``/clearance``; one on ``/tf_static``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .scene import POINTS_PER_SEGMENT, goal_tolerance, hex_rgb, segment_colors, segment_slices

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = ["LATCHED_TOPICS", "SCHEMAS", "frame_names", "joint_names", "offered_qos", "quaternions", "read_mcap_summary",
           "segment_frames", "topics_for", "write_mcap"]

_SEP = "=" * 80

# ROS 2 (Humble and later) message definitions, written out so that the file is self-describing.
_DEFS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/PointStamped": "std_msgs/Header header\nPoint point\n",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data\n",
    "std_msgs/Float64": "float64 data\n",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation\n",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "sensor_msgs/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    ),
    "visualization_msgs/UVCoordinate": "float64 u\nfloat64 v\n",
    "visualization_msgs/MeshFile": "string filename\nuint8[] data\n",
    "visualization_msgs/Marker": """int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates
string text
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
""",
    "visualization_msgs/MarkerArray": "Marker[] markers\n",
}

# Dependencies of each top-level type, in the depth-first order `ros2 bag` writes them.
_DEPS: dict[str, list[str]] = {
    "visualization_msgs/MarkerArray": [
        "visualization_msgs/Marker",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "std_msgs/ColorRGBA",
        "builtin_interfaces/Duration",
        "sensor_msgs/CompressedImage",
        "visualization_msgs/UVCoordinate",
        "visualization_msgs/MeshFile",
    ],
    "sensor_msgs/JointState": ["std_msgs/Header", "builtin_interfaces/Time"],
    "geometry_msgs/PointStamped": ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Point"],
    "std_msgs/Float64": [],
    "tf2_msgs/TFMessage": [
        "geometry_msgs/TransformStamped",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3",
        "geometry_msgs/Quaternion",
    ],
}


def _schema_text(short: str) -> str:
    parts = [_DEFS[short].rstrip("\n")]
    for dep in _DEPS[short]:
        parts.append(f"{_SEP}\nMSG: {dep}\n{_DEFS[dep].rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


#: Full schema names (``pkg/msg/Type``) -> concatenated ROS 2 message definition text.
SCHEMAS: dict[str, str] = {
    "visualization_msgs/msg/MarkerArray": _schema_text("visualization_msgs/MarkerArray"),
    "sensor_msgs/msg/JointState": _schema_text("sensor_msgs/JointState"),
    "geometry_msgs/msg/PointStamped": _schema_text("geometry_msgs/PointStamped"),
    "std_msgs/msg/Float64": _schema_text("std_msgs/Float64"),
    "tf2_msgs/msg/TFMessage": _schema_text("tf2_msgs/TFMessage"),
}

_LINE_STRIP, _SPHERE = 4, 2
_ADD, _DELETE = 0, 2
_IDENTITY_POSE = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


#: Topics offered transient-local (latched): a subscriber that joins later still gets the last message.
LATCHED_TOPICS = frozenset({"/tf_static"})
# rmw's enum values, as ros2 bag writes them for its MCAP storage (which reads the metadata as
# version 2: integers): history keep_last = 1, reliability reliable = 1, durability
# transient_local = 1 / volatile = 2, liveliness automatic = 1; a zero duration = unspecified.
_RMW_KEEP_LAST, _RMW_RELIABLE, _RMW_TRANSIENT_LOCAL, _RMW_VOLATILE, _RMW_AUTOMATIC = 1, 1, 1, 2, 1


def offered_qos(topic: str, depth: int = 10) -> str:
    """The ``offered_qos_profiles`` channel metadata of ``topic``: a YAML list of one profile, as
    ``ros2 bag`` records it (reliable, keep-last ``depth``; transient-local for
    :data:`LATCHED_TOPICS` with depth 1, volatile otherwise)."""
    latched = topic in LATCHED_TOPICS
    durability = _RMW_TRANSIENT_LOCAL if latched else _RMW_VOLATILE
    zero = "\n    sec: 0\n    nsec: 0"
    return (f"- history: {_RMW_KEEP_LAST}\n  depth: {1 if latched else int(depth)}\n  reliability: {_RMW_RELIABLE}\n"
            f"  durability: {durability}\n  deadline:{zero}\n  lifespan:{zero}\n  liveliness: {_RMW_AUTOMATIC}\n"
            f"  liveliness_lease_duration:{zero}\n  avoid_ros_namespace_conventions: false\n")


def topics_for(n_segments: int) -> dict[str, str]:
    """Topic -> schema name of a recording of a robot with ``n_segments`` segments."""
    topics = {
        "/backbone/true": "visualization_msgs/msg/MarkerArray",
        "/backbone/estimated": "visualization_msgs/msg/MarkerArray",
        "/obstacles": "visualization_msgs/msg/MarkerArray",
        "/goal": "visualization_msgs/msg/MarkerArray",
        "/tendons/true": "sensor_msgs/msg/JointState",
        "/tendons/estimated": "sensor_msgs/msg/JointState",
        "/tendons/command": "sensor_msgs/msg/JointState",
    }
    topics.update({f"/tip_sensor/seg{i}": "geometry_msgs/msg/PointStamped" for i in range(n_segments)})
    topics["/clearance"] = "std_msgs/msg/Float64"
    topics["/tip_error"] = "std_msgs/msg/Float64"
    topics.update({f"/tendon_rate/{name}": "std_msgs/msg/Float64" for name in joint_names(n_segments)})
    topics["/tf"] = "tf2_msgs/msg/TFMessage"
    topics["/tf_static"] = "tf2_msgs/msg/TFMessage"
    return topics


def joint_names(n_segments: int) -> list[str]:
    """``seg{i}_tendon{j}`` for every tendon, base segment first."""
    return [f"seg{i}_tendon{j}" for i in range(n_segments) for j in range(3)]


def frame_names(n_segments: int) -> list[tuple[str, str]]:
    """(parent, child) of each ``/tf`` transform: ``base`` -> ``seg0`` -> ``seg1`` -> ..."""
    names = ["base"] + [f"seg{i}" for i in range(n_segments)]
    return list(zip(names[:-1], names[1:]))


def quaternions(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as (x, y, z, w), w >= 0, of rotation matrices (..., 3, 3)
    (Shepperd's method: the largest of w, x, y, z is found first, so no branch divides by a
    small number)."""
    R = np.asarray(rot, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    cand = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=-1)
    k = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], axis=-1)[..., 0], 1e-300))
    d21, d02, d10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    s21, s02, s10 = R[..., 2, 1] + R[..., 1, 2], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 0] + R[..., 0, 1]
    q = np.where(
        (k == 0)[..., None], np.stack([d21 / s, d02 / s, d10 / s, s / 4], axis=-1),
        np.where((k == 1)[..., None], np.stack([s / 4, s10 / s, s02 / s, d21 / s], axis=-1),
                 np.where((k == 2)[..., None], np.stack([s10 / s, s / 4, s21 / s, d02 / s], axis=-1),
                          np.stack([s02 / s, s21 / s, s / 4, d10 / s], axis=-1))))
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def segment_frames(robot: Any, q: np.ndarray) -> np.ndarray:
    """(F, N, 4, 4) transforms of ``/tf``: segment i's end frame relative to segment i-1's (the
    base for i = 0), from ``robot.pose`` at sigma = 1..N for each of the F states ``q`` (F, 3N)."""
    q = np.asarray(q, dtype=np.float64)
    n = int(robot.n_segments)
    sig = np.arange(1, n + 1, dtype=np.float64)
    world = np.stack([np.asarray(robot.pose(qk, sig), dtype=np.float64).reshape(n, 4, 4) for qk in q]) \
        if len(q) else np.zeros((0, n, 4, 4))
    parent = np.concatenate([np.broadcast_to(np.eye(4), (len(q), 1, 4, 4)), world[:, :-1]], axis=1)
    # inverse of a rigid transform: [R^T, -R^T p]
    inv = np.zeros_like(parent)
    rt = np.swapaxes(parent[..., :3, :3], -1, -2)
    inv[..., :3, :3] = rt
    inv[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, parent[..., :3, 3])
    inv[..., 3, 3] = 1.0
    return inv @ world


def _rgba(c: str, alpha: float = 1.0) -> dict[str, float]:
    r, g, b = hex_rgb(c)
    return {"r": r, "g": g, "b": b, "a": float(alpha)}


def _points(p: np.ndarray) -> list[dict[str, float]]:
    return [{"x": x, "y": y, "z": z} for x, y, z in p.tolist()]


def write_mcap(result: AnyResult, path: str | Path, every: int = 1) -> dict[str, int]:
    """Write ``result`` as an MCAP file of ROS 2 messages (topics in the module docstring).

    Args:
        result: the run.
        path: destination (.mcap), zstd-compressed chunks.
        every: write every ``every``-th tick (1 = all ticks).

    Returns:
        Topic -> number of messages written.
    """
    from mcap_ros2.writer import Writer

    if int(every) < 1:
        raise ValueError(f"every: expected a positive integer, got {every}")
    every = int(every)
    path = Path(path)
    t = np.asarray(result.t, dtype=np.float64)
    sel = np.arange(0, len(t), every)
    pps = POINTS_PER_SEGMENT

    q_true = np.asarray(result.q_true, dtype=np.float64)[sel]
    q_est = np.asarray(result.q_est, dtype=np.float64)[sel]
    u = np.asarray(result.commands, dtype=np.float64)[sel]
    n = q_true.shape[1] // 3
    robot = result.robot
    bt = np.asarray(robot.backbone(q_true, points_per_segment=pps), dtype=np.float64).reshape(len(sel), -1, 3)
    be = np.asarray(robot.backbone(q_est, points_per_segment=pps), dtype=np.float64).reshape(len(sel), -1, 3)
    try:
        radii = np.asarray(robot.radii, dtype=np.float64).reshape(n)
    except AttributeError:  # older core without Robot.radii
        radii = np.full(n, 0.005)
    meas = np.asarray(result.measurements, dtype=np.float64).reshape(len(t), n, 3)[sel]
    meas_ok = np.all(np.isfinite(meas), axis=2)
    goals = np.asarray(result.goals, dtype=np.float64)[sel]
    spheres = np.asarray(result.spheres, dtype=np.float64)
    spheres = spheres.reshape(spheres.shape[0], -1, 4)[sel]
    active = np.asarray(result.active_segments).reshape(-1)[sel]
    stamps = np.round(t[sel] * 1e9).astype(np.int64)
    tol = goal_tolerance(result)

    names = joint_names(n)
    clearance = np.asarray(result.clearance, dtype=np.float64).reshape(-1)[sel]
    tip_error = np.asarray(result.tip_error, dtype=np.float64).reshape(-1)[sel]
    rel = segment_frames(robot, q_true)
    rel_t = rel[..., :3, 3]
    rel_q = quaternions(rel[..., :3, :3])
    links = frame_names(n)
    seg_col = [_rgba(c) for c in segment_colors(n)]
    est_col = _rgba("#222222", 0.9)
    sph_col = _rgba("#303030", 0.55)
    goal_col = _rgba("#d62728", 0.8)
    slices = segment_slices(n, pps)
    counts = {topic: 0 for topic in topics_for(n)}

    with open(path, "wb") as f:
        writer = Writer(f)
        schemas = {name: writer.register_msgdef(name, text) for name, text in SCHEMAS.items()}
        ma, js, ps = (schemas["visualization_msgs/msg/MarkerArray"], schemas["sensor_msgs/msg/JointState"],
                      schemas["geometry_msgs/msg/PointStamped"])
        f64, tf = schemas["std_msgs/msg/Float64"], schemas["tf2_msgs/msg/TFMessage"]
        # mcap_ros2's writer registers a channel without metadata on a topic's first message and
        # has no argument for it: register the channel with its QoS first (on the topic's first
        # message, so that a topic without messages has no channel, as before); the writer then
        # finds it by topic.
        channel_ids = writer._channel_ids  # noqa: SLF001 - no public channel-metadata argument

        def put(topic: str, schema: Any, msg: dict, ns: int, seq: int) -> None:
            if topic not in channel_ids:
                channel_ids[topic] = writer._writer.register_channel(  # noqa: SLF001
                    topic=topic, message_encoding="cdr", schema_id=schema.id, metadata={"offered_qos_profiles": offered_qos(topic)})
            writer.write_message(topic, schema, msg, log_time=ns, publish_time=ns, sequence=seq)
            counts[topic] += 1

        t0 = int(stamps[0]) if len(stamps) else 0
        static = {"header": {"stamp": {"sec": t0 // 1_000_000_000, "nanosec": t0 % 1_000_000_000}, "frame_id": "world"},
                  "child_frame_id": "base",
                  "transform": {"translation": {"x": 0.0, "y": 0.0, "z": 0.0}, "rotation": _IDENTITY_POSE["orientation"]}}
        put("/tf_static", tf, {"transforms": [static]}, t0, 0)

        for f_i, ns in enumerate(stamps.tolist()):
            header = {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": "world"}

            def marker(ns_name: str, mid: int, mtype: int, action: int = _ADD, **kw: Any) -> dict:
                m = {"header": header, "ns": ns_name, "id": mid, "type": mtype, "action": action,
                     "pose": _IDENTITY_POSE, "frame_locked": False}
                m.update(kw)
                return m

            true_markers = [
                marker("backbone_true", i, _LINE_STRIP, scale={"x": float(2 * radii[i]), "y": 0.0, "z": 0.0},
                       color=seg_col[i], points=_points(bt[f_i, sl]))
                for i, sl in enumerate(slices)
            ]
            est_markers = [
                marker("backbone_estimated", i, _LINE_STRIP, scale={"x": 0.002, "y": 0.0, "z": 0.0},
                       color=est_col, points=_points(be[f_i, sl]))
                if i < active[f_i] else marker("backbone_estimated", i, _LINE_STRIP, action=_DELETE)
                for i, sl in enumerate(slices)
            ]
            obstacles = [
                marker("obstacles", k, _SPHERE,
                       pose={"position": {"x": c[0], "y": c[1], "z": c[2]}, "orientation": _IDENTITY_POSE["orientation"]},
                       scale={"x": 2 * c[3], "y": 2 * c[3], "z": 2 * c[3]}, color=sph_col)
                for k, c in enumerate(spheres[f_i].tolist())
            ]
            g = goals[f_i].tolist()
            goal = [marker("goal", 0, _SPHERE,
                           pose={"position": {"x": g[0], "y": g[1], "z": g[2]}, "orientation": _IDENTITY_POSE["orientation"]},
                           scale={"x": 2 * tol, "y": 2 * tol, "z": 2 * tol}, color=goal_col)]
            put("/backbone/true", ma, {"markers": true_markers}, ns, f_i)
            put("/backbone/estimated", ma, {"markers": est_markers}, ns, f_i)
            put("/obstacles", ma, {"markers": obstacles}, ns, f_i)
            put("/goal", ma, {"markers": goal}, ns, f_i)
            put("/tendons/true", js, {"header": header, "name": names, "position": q_true[f_i].tolist()}, ns, f_i)
            put("/tendons/estimated", js, {"header": header, "name": names, "position": q_est[f_i].tolist()}, ns, f_i)
            put("/tendons/command", js, {"header": header, "name": names, "velocity": u[f_i].tolist()}, ns, f_i)
            for i in np.flatnonzero(meas_ok[f_i]).tolist():
                x, y, z = meas[f_i, i].tolist()
                put(f"/tip_sensor/seg{i}", ps, {"header": header, "point": {"x": x, "y": y, "z": z}}, ns, f_i)
            if np.isfinite(clearance[f_i]):
                put("/clearance", f64, {"data": float(clearance[f_i])}, ns, f_i)
            if np.isfinite(tip_error[f_i]):
                put("/tip_error", f64, {"data": float(tip_error[f_i])}, ns, f_i)
            for name, rate in zip(names, u[f_i].tolist()):
                put(f"/tendon_rate/{name}", f64, {"data": rate}, ns, f_i)
            transforms = []
            for i, (parent, child) in enumerate(links):
                (tx, ty, tz), (qx, qy, qz, qw) = rel_t[f_i, i].tolist(), rel_q[f_i, i].tolist()
                transforms.append({"header": dict(header, frame_id=parent), "child_frame_id": child,
                                   "transform": {"translation": {"x": tx, "y": ty, "z": tz},
                                                 "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}})
            put("/tf", tf, {"transforms": transforms}, ns, f_i)
        sc = getattr(result, "scenario", None)
        writer.add_metadata("continuum_nav", {
            "scenario": str(getattr(sc, "name", "") if sc is not None else ""),
            "method": str(getattr(result, "method", "")),
            "seed": str(getattr(result, "seed", 0)),
            "every": str(every),
        })
        writer.finish()
    return counts


def read_mcap_summary(path: str | Path) -> dict[str, Any]:
    """Read an MCAP file back (for tests and quick checks).

    Returns:
        ``{"counts": topic -> message count, "schemas": topic -> schema name,
        "first": topic -> first decoded message (a SimpleNamespace tree),
        "tf": child frame -> parent frame (first ``/tf`` and ``/tf_static`` messages),
        "start_time"/"end_time": log times [ns], "profile": the header profile,
        "metadata": topic -> the channel's metadata (``offered_qos_profiles``)}``.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        channels = summary.channels if summary else {}
        schemas = summary.schemas if summary else {}
        counts: dict[str, int] = {ch.topic: 0 for ch in channels.values()}
        if summary is not None and summary.statistics is not None:
            for cid, c in summary.statistics.channel_message_counts.items():
                counts[channels[cid].topic] = int(c)
        first: dict[str, Any] = {}
        for ch in channels.values():
            for _, _, _, decoded in reader.iter_decoded_messages(topics=[ch.topic]):
                first[ch.topic] = decoded
                break
        stats = summary.statistics if summary else None
        tree = {tr.child_frame_id: tr.header.frame_id
                for topic in ("/tf_static", "/tf") if topic in first for tr in first[topic].transforms}
        return {
            "counts": counts,
            "tf": tree,
            "schemas": {ch.topic: schemas[ch.schema_id].name for ch in channels.values() if ch.schema_id in schemas},
            "first": first,
            "start_time": stats.message_start_time if stats else None,
            "end_time": stats.message_end_time if stats else None,
            "profile": header.profile,
            "metadata": {ch.topic: dict(ch.metadata) for ch in channels.values()},
        }
