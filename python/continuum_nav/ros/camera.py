"""Depth cameras on ROS 2 into the core's camera map (``cn.VoxelMap``, docs/point-clouds.md
"Camera map"). Each camera is a topic namespace N (the node's ``cameras`` parameter, default
``camera``): ``N/depth`` (``sensor_msgs/Image``, ``32FC1`` metres or ``16UC1`` millimetres, REP
118), ``N/camera_info`` (``sensor_msgs/CameraInfo``: the rectified image's ``K``) and ``N/pose``
(``geometry_msgs/PoseStamped``: the optical frame, x right, y down, z forward, in the node's
frame). All cameras feed one map, each in its fixed slot of ``integrate``'s frame list (the map
follows each camera's clusters by that index); the robot's estimated body is masked out, and the
navigator takes the map's cloud (occupied and unknown cells near the body, each with its motion)
beside the other obstacle inputs.

Synchronisation (:class:`CameraInput`): each camera's latest image is held, and the map
integrates once every camera has a new one (t = the newest stamp of the set), so no image is
fused twice. A camera that does not deliver must not stop the map for the others: once the
first image held since the last integration has waited ``sync_timeout`` seconds (the node's
monotonic clock, on arrival: a silent camera sends no stamps, and a bad stamp must not cut or
stretch the wait), the map integrates what is held, with an empty frame (one NaN pixel: no
reading, which carves and hits nothing) in each slot without a new image. A camera that missed
a set is not waited for again until it delivers.

The pose comes on a topic, not from TF: the ``tf2_ros`` Python packages are not among the pip
wheels this project installs; a static transform is one ``PoseStamped`` publisher away
(``ros2 topic pub`` with the camera's mount).

Pure conversions (messages in, arrays out, :class:`~.messages.Malformed` with a short kind on bad
input; ``name`` is the camera's namespace, which the message names) and :class:`CameraInput`,
which holds the map, each camera's last intrinsics and pose, and the images held for the next
integration.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image

from .messages import Malformed, _check_frame

__all__ = ["CameraInput", "camera_info", "depth_from_image", "depth_image", "empty_frame", "intrinsics_from_info", "pose_from_stamped", "pose_stamped"]

#: Largest image side accepted [px] (a bound on the memory a message may make the node allocate).
MAX_SIDE = 4096
#: Readings within this of the estimated body are the robot's own [m], on top of the map's voxel.
BODY_GROW = 0.003


def depth_from_image(msg: Image, name: str = "camera") -> np.ndarray:
    """A depth ``Image`` -> (H, W) float64 depths along the optical axis [m] (NaN: no reading,
    +inf: nothing in range, as REP 118; 16UC1's 0 is no reading). Decoded with one
    ``numpy.frombuffer`` (row padding and endianness honoured).

    Raises:
        Malformed: kind ``depth`` (encoding, size or buffer).
    """
    h, w = int(msg.height), int(msg.width)
    if not (0 < h <= MAX_SIDE and 0 < w <= MAX_SIDE):
        raise Malformed("depth", f"{name}/depth: expected 1-{MAX_SIDE} rows and columns, got {h}x{w}")
    kinds = {"32FC1": "f4", "16UC1": "u2"}
    if msg.encoding not in kinds:
        raise Malformed("depth", f"{name}/depth: expected encoding 32FC1 (m) or 16UC1 (mm), got {msg.encoding!r}")
    size = int(kinds[msg.encoding][1])
    step = int(msg.step)
    buf = memoryview(msg.data).cast("B")
    if step < w * size or len(buf) < step * (h - 1) + w * size:
        raise Malformed("depth", f"{name}/depth: {len(buf)} bytes for {h} rows of {w} {msg.encoding} pixels (step {step})")
    dtype = np.dtype((">" if msg.is_bigendian else "<") + kinds[msg.encoding])
    raw = np.frombuffer(buf, dtype=np.uint8, count=step * (h - 1) + w * size)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(h, w * size), strides=(step, 1), writeable=False)
    depth = np.ascontiguousarray(rows).view(dtype).reshape(h, w).astype(np.float64)
    if msg.encoding == "16UC1":
        return np.where(depth == 0, np.nan, depth * 1e-3)
    return depth


def intrinsics_from_info(msg: CameraInfo, name: str = "camera") -> dict[str, float | int]:
    """A ``CameraInfo`` -> ``{"fx", "fy", "cx", "cy", "width", "height"}`` from ``K`` (pixel
    centres at integers, as ROS gives them). The image must be rectified: a non-zero distortion
    is refused (the map does not undistort)."""
    k = np.asarray(msg.k, dtype=np.float64)
    if k.shape != (9,) or not np.isfinite(k).all():
        raise Malformed("camera_info", f"{name}/camera_info: expected a finite 3x3 K")
    d = np.asarray(msg.d, dtype=np.float64)
    if d.size and not (np.isfinite(d).all() and (d == 0).all()):
        raise Malformed("camera_info", f"{name}/camera_info: expected a rectified camera (all of D zero), got a distortion")
    return {"fx": float(k[0]), "fy": float(k[4]), "cx": float(k[2]), "cy": float(k[5]), "width": int(msg.width), "height": int(msg.height)}


def pose_from_stamped(msg: PoseStamped, frame: str = "world", name: str = "camera") -> tuple[np.ndarray, np.ndarray]:
    """A ``PoseStamped`` of the optical frame -> (position (3,) [m], orientation [w, x, y, z])."""
    _check_frame(msg.header.frame_id, frame, f"{name}/pose")
    p, q = msg.pose.position, msg.pose.orientation
    pos = np.array([p.x, p.y, p.z], dtype=np.float64)
    quat = np.array([q.w, q.x, q.y, q.z], dtype=np.float64)
    scale = float(np.abs(quat).max()) if np.isfinite(quat).all() else 0.0
    if not (np.isfinite(pos).all() and scale > 0.0):
        raise Malformed("camera pose", f"{name}/pose: expected a finite position and a non-zero finite quaternion")
    return pos, quat / scale  # scaled, not normalised: a norm of 1e300-sized entries would overflow


def depth_image(depth: np.ndarray, stamp: Time, frame: str = "camera_optical") -> Image:
    """(H, W) depths [m] -> a 32FC1 ``Image`` (NaN and +inf kept)."""
    d = np.ascontiguousarray(np.asarray(depth, dtype="<f4"))
    msg = Image()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.height, msg.width = d.shape
    msg.encoding, msg.is_bigendian, msg.step = "32FC1", False, 4 * d.shape[1]
    msg.data = d.tobytes()
    return msg


def camera_info(fx: float, fy: float, cx: float, cy: float, width: int, height: int, stamp: Time, frame: str = "camera_optical") -> CameraInfo:
    """A rectified camera's ``CameraInfo`` (``K`` from fx, fy, cx, cy [px]; D empty)."""
    msg = CameraInfo()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.width, msg.height = int(width), int(height)
    msg.k = [float(fx), 0.0, float(cx), 0.0, float(fy), float(cy), 0.0, 0.0, 1.0]
    return msg


def pose_stamped(position: Any, orientation: Any, stamp: Time, frame: str = "world") -> PoseStamped:
    """The optical frame's pose: position (3,) [m], orientation [w, x, y, z]."""
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    p, q = np.asarray(position, dtype=float), np.asarray(orientation, dtype=float)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
    msg.pose.orientation.w, msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z = (float(v) for v in q)
    return msg


def empty_frame(max_range: float) -> dict[str, Any]:
    """The frame of a slot without a new image: one NaN pixel (no reading) with unit intrinsics
    at the origin, looking along z. A missing reading frees nothing (its ray is known free up to
    range 0) and hits nothing, so every cell stays as it was (docs/point-clouds.md: cells no
    camera sees keep their state); the slot's clusters start afresh."""
    return {"depth": np.full((1, 1), np.nan), "position": np.zeros(3), "orientation": np.array([1.0, 0.0, 0.0, 0.0]),
            "fx": 1.0, "fy": 1.0, "cx": 0.0, "cy": 0.0, "max_range": float(max_range)}


class _Camera:
    """One camera's slot: its namespace, latest intrinsics and pose, and the frame held for the
    next integration (with its stamp)."""

    __slots__ = ("name", "intrinsics", "pose", "held", "stamp", "fused", "silent")

    def __init__(self, name: str):
        self.name = name
        self.intrinsics: dict[str, float | int] | None = None
        self.pose: tuple[np.ndarray, np.ndarray] | None = None
        self.held: dict[str, Any] | None = None
        self.stamp = 0.0
        self.fused = 0  # images of this camera integrated
        self.silent = False  # missed the last set: not waited for until it delivers again


class CameraInput:
    """The camera map of the node's depth cameras: per camera the latest intrinsics and pose and
    the image held for the next integration; one map they are all fused into (module docstring).

    Args:
        cn: the ``continuum_nav`` package.
        robot: the robot (its body is masked out of the frames and freed in the map).
        map_config: ``[sensor.map]`` settings (the scenario's; ``enabled`` plays no part here).
        max_range: readings beyond this are nothing [m].
        names: the cameras' topic namespaces, in slot order.
        sync_timeout: seconds the first held image waits for the other cameras' images.
        clock: monotonic seconds (injectable for tests).
    """

    def __init__(self, cn: Any, robot: Any, map_config: dict[str, Any] | None = None, max_range: float = 2.0,
                 names: Sequence[str] = ("camera",), sync_timeout: float = 0.1, clock: Callable[[], float] = time.monotonic):
        self._new_map = lambda: cn.VoxelMap(map_config)
        self.map = self._new_map()
        # readings this close to the estimated body are its own (read once: the config getter builds a dict)
        self.grow = BODY_GROW + float(self.map.config["voxel"])
        self.robot = robot
        self.sigmas = np.asarray(robot.backbone_sigmas(20), dtype=np.float64)
        n = robot.n_segments
        radii = np.asarray(robot.radii, dtype=np.float64)
        # each sample's radius: that of the segment it lies on
        self.radii = radii[np.minimum(np.floor(self.sigmas).astype(int), n - 1)]
        self.max_range = float(max_range)
        self.cameras = [_Camera(str(name)) for name in names]
        if not self.cameras:
            raise ValueError("names: expected at least one camera namespace")
        self.sync_timeout = float(sync_timeout)
        self.clock = clock
        self._empty = empty_frame(self.max_range)
        self._since: float | None = None  # clock time of the first image held since the last integration
        self.frames = 0  # integrations of the map

    def reset(self) -> None:
        """Forgets the map and the held images (the intrinsics and the poses stay)."""
        self.map = self._new_map()
        self.frames = 0
        for cam in self.cameras:
            cam.held, cam.silent = None, False
        self._since = None

    def on_info(self, index: int, msg: CameraInfo) -> None:
        cam = self.cameras[index]
        cam.intrinsics = intrinsics_from_info(msg, cam.name)

    def on_pose(self, index: int, msg: PoseStamped, frame: str) -> None:
        cam = self.cameras[index]
        cam.pose = pose_from_stamped(msg, frame, cam.name)

    def hold(self, index: int, msg: Image, t: float) -> None:
        """Checks camera ``index``'s depth image taken at ``t`` [s] and holds it (with the
        camera's intrinsics and pose of now) for the next integration, in place of an older one."""
        cam = self.cameras[index]
        if cam.intrinsics is None or cam.pose is None:
            missing = " and ".join(f"{cam.name}/{k}" for k, v in (("camera_info", cam.intrinsics), ("pose", cam.pose)) if v is None)
            raise Malformed("camera setup", f"{cam.name}/depth: no {missing} yet")
        depth = depth_from_image(msg, cam.name)
        k = cam.intrinsics
        if depth.shape != (k["height"], k["width"]):
            raise Malformed("depth", f"{cam.name}/depth: {depth.shape[0]}x{depth.shape[1]} pixels, "
                                     f"camera_info says {k['height']}x{k['width']}")
        position, orientation = cam.pose
        cam.held = {"depth": depth, "position": position, "orientation": orientation, "fx": k["fx"], "fy": k["fy"],
                    "cx": k["cx"], "cy": k["cy"], "max_range": self.max_range, "grow": self.grow}
        cam.stamp = float(t)
        cam.silent = False
        if self._since is None:
            self._since = self.clock()

    def due(self) -> bool:
        """Whether the held images make a set: every camera not silent has a new image, or the
        first of them has waited ``sync_timeout``."""
        if self._since is None:
            return False
        return all(c.held is not None or c.silent for c in self.cameras) or self.clock() - self._since >= self.sync_timeout

    def fuse(self, q: np.ndarray) -> tuple[Any, list[tuple[str, Malformed]]]:
        """Integrates the held images (each in its camera's slot, an empty frame in the others)
        with the body of the estimated state ``q`` -> (the map's cloud for the navigator, or None
        when nothing was fused; the images the map refused, as (topic, Malformed), to report).
        A refused image's slot gets an empty frame and the others are integrated all the same."""
        cams = self.cameras
        held = [c for c in cams if c.held is not None]
        if not held:
            return None, []
        t = max(c.stamp for c in held)
        frames = [self._empty if c.held is None else c.held for c in cams]
        for c in cams:
            c.silent, c.held = c.held is None, None
        self._since = None
        body = np.column_stack([np.asarray(self.robot.position(q, self.sigmas), dtype=np.float64), self.radii])
        dropped: list[tuple[str, Malformed]] = []
        while True:  # each pass empties one more slot, or raises
            try:
                self.map.integrate(frames, body, t)
                break
            except ValueError as e:
                text = " ".join(str(e).split())
                m = re.match(r"frames\[(\d+)\]", text)
                k = int(m[1]) if m else -1
                if not 0 <= k < len(cams) or frames[k] is self._empty:
                    raise Malformed("camera frame", f"cameras: {text}") from None
                dropped.append((f"{cams[k].name}/depth", Malformed("camera frame", f"{cams[k].name}: {text}")))
                frames[k] = self._empty
                if all(f is self._empty for f in frames):
                    return None, dropped
        self.frames += 1
        for c, f in zip(cams, frames):
            c.fused += f is not self._empty
        return self.map.cloud, dropped
