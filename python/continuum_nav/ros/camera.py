"""A depth camera on ROS 2 into the core's camera map (``cn.VoxelMap``, docs/point-clouds.md
"Camera map"): ``camera/depth`` (``sensor_msgs/Image``, ``32FC1`` metres or ``16UC1``
millimetres, REP 118), ``camera/camera_info`` (``sensor_msgs/CameraInfo``: the rectified image's
``K``) and ``camera/pose`` (``geometry_msgs/PoseStamped``: the optical frame, x right, y down, z
forward, in the node's frame). Every depth image is fused, with the robot's estimated body
masked out, into the map; the navigator then takes the map's cloud (occupied and unknown cells
near the body, each with its motion) beside the other obstacle inputs.

The pose comes on a topic, not from TF: the ``tf2_ros`` Python packages are not among the pip
wheels this project installs; a static transform is one ``PoseStamped`` publisher away
(``ros2 topic pub`` with the camera's mount).

Pure conversions (messages in, arrays out, :class:`~.messages.Malformed` with a short kind on bad
input) and :class:`CameraInput`, which holds the map and the last intrinsics and pose.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image

from .messages import Malformed, _check_frame

__all__ = ["CameraInput", "camera_info", "depth_from_image", "depth_image", "intrinsics_from_info", "pose_from_stamped", "pose_stamped"]

#: Largest image side accepted [px] (a bound on the memory a message may make the node allocate).
MAX_SIDE = 4096
#: Readings within this of the estimated body are the robot's own [m], on top of the map's voxel.
BODY_GROW = 0.003


def depth_from_image(msg: Image) -> np.ndarray:
    """A depth ``Image`` -> (H, W) float64 depths along the optical axis [m] (NaN: no reading,
    +inf: nothing in range, as REP 118; 16UC1's 0 is no reading). Decoded with one
    ``numpy.frombuffer`` (row padding and endianness honoured).

    Raises:
        Malformed: kind ``depth`` (encoding, size or buffer).
    """
    h, w = int(msg.height), int(msg.width)
    if not (0 < h <= MAX_SIDE and 0 < w <= MAX_SIDE):
        raise Malformed("depth", f"camera/depth: expected 1-{MAX_SIDE} rows and columns, got {h}x{w}")
    kinds = {"32FC1": "f4", "16UC1": "u2"}
    if msg.encoding not in kinds:
        raise Malformed("depth", f"camera/depth: expected encoding 32FC1 (m) or 16UC1 (mm), got {msg.encoding!r}")
    size = int(kinds[msg.encoding][1])
    step = int(msg.step)
    buf = memoryview(msg.data).cast("B")
    if step < w * size or len(buf) < step * (h - 1) + w * size:
        raise Malformed("depth", f"camera/depth: {len(buf)} bytes for {h} rows of {w} {msg.encoding} pixels (step {step})")
    dtype = np.dtype((">" if msg.is_bigendian else "<") + kinds[msg.encoding])
    raw = np.frombuffer(buf, dtype=np.uint8, count=step * (h - 1) + w * size)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(h, w * size), strides=(step, 1), writeable=False)
    depth = np.ascontiguousarray(rows).view(dtype).reshape(h, w).astype(np.float64)
    if msg.encoding == "16UC1":
        return np.where(depth == 0, np.nan, depth * 1e-3)
    return depth


def intrinsics_from_info(msg: CameraInfo) -> dict[str, float | int]:
    """A ``CameraInfo`` -> ``{"fx", "fy", "cx", "cy", "width", "height"}`` from ``K`` (pixel
    centres at integers, as ROS gives them). The image must be rectified: a non-zero distortion
    is refused (the map does not undistort)."""
    k = np.asarray(msg.k, dtype=np.float64)
    if k.shape != (9,) or not np.isfinite(k).all():
        raise Malformed("camera_info", "camera/camera_info: expected a finite 3x3 K")
    d = np.asarray(msg.d, dtype=np.float64)
    if d.size and not (np.isfinite(d).all() and (d == 0).all()):
        raise Malformed("camera_info", "camera/camera_info: expected a rectified camera (all of D zero), got a distortion")
    return {"fx": float(k[0]), "fy": float(k[4]), "cx": float(k[2]), "cy": float(k[5]), "width": int(msg.width), "height": int(msg.height)}


def pose_from_stamped(msg: PoseStamped, frame: str = "world") -> tuple[np.ndarray, np.ndarray]:
    """A ``PoseStamped`` of the optical frame -> (position (3,) [m], orientation [w, x, y, z])."""
    _check_frame(msg.header.frame_id, frame, "camera/pose")
    p, q = msg.pose.position, msg.pose.orientation
    pos = np.array([p.x, p.y, p.z], dtype=np.float64)
    quat = np.array([q.w, q.x, q.y, q.z], dtype=np.float64)
    scale = float(np.abs(quat).max()) if np.isfinite(quat).all() else 0.0
    if not (np.isfinite(pos).all() and scale > 0.0):
        raise Malformed("camera pose", "camera/pose: expected a finite position and a non-zero finite quaternion")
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


class CameraInput:
    """The camera map of one depth camera on the node: the latest intrinsics and pose, and the map
    each depth image is fused into.

    Args:
        cn: the ``continuum_nav`` package.
        robot: the robot (its body is masked out of the frames and freed in the map).
        map_config: ``[sensor.map]`` settings (the scenario's; ``enabled`` plays no part here).
        max_range: readings beyond this are nothing [m].
    """

    def __init__(self, cn: Any, robot: Any, map_config: dict[str, Any] | None = None, max_range: float = 2.0):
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
        self.intrinsics: dict[str, float | int] | None = None
        self.pose: tuple[np.ndarray, np.ndarray] | None = None
        self.frames = 0

    def reset(self) -> None:
        """Forgets the map (the intrinsics and the pose stay)."""
        self.map = self._new_map()
        self.frames = 0

    def on_info(self, msg: CameraInfo) -> None:
        self.intrinsics = intrinsics_from_info(msg)

    def on_pose(self, msg: PoseStamped, frame: str) -> None:
        self.pose = pose_from_stamped(msg, frame)

    def on_depth(self, msg: Image, q: np.ndarray, t: float) -> Any:
        """Fuses one depth image taken at ``t`` [s] with the body of the estimated state ``q``;
        returns the map's cloud (a ``PointCloud`` with motion) for the navigator."""
        if self.intrinsics is None or self.pose is None:
            missing = " and ".join(k for k, v in (("camera/camera_info", self.intrinsics), ("camera/pose", self.pose)) if v is None)
            raise Malformed("camera setup", f"camera/depth: no {missing} yet")
        depth = depth_from_image(msg)
        cam = self.intrinsics
        if depth.shape != (cam["height"], cam["width"]):
            raise Malformed("depth", f"camera/depth: {depth.shape[0]}x{depth.shape[1]} pixels, camera_info says {cam['height']}x{cam['width']}")
        points = np.asarray(self.robot.position(q, self.sigmas), dtype=np.float64)
        body = np.column_stack([points, self.radii])
        position, orientation = self.pose
        frame = {"depth": depth, "position": position, "orientation": orientation, "fx": cam["fx"], "fy": cam["fy"],
                 "cx": cam["cx"], "cy": cam["cy"], "max_range": self.max_range, "grow": self.grow}
        try:
            self.map.integrate([frame], body, t)
        except ValueError as e:
            raise Malformed("camera frame", f"camera: {' '.join(str(e).split())}") from None
        self.frames += 1
        return self.map.cloud
