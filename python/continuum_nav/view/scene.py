"""Drawing a :class:`~.frame.Frame` into a viser scene.

One :class:`SceneDrawer` owns every scene node; :meth:`SceneDrawer.draw` updates them from a
frame with three Rust calls (the true body's poses, the estimated backbone, the PSPs) and numpy
for the meshes, so the cost per frame does not grow with the number of points drawn.

Colours (RGB) are module constants, so tests can look for them in screenshots.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .frame import Frame
from .geometry import TubeMesh, arrow_segments, segment_of

__all__ = ["SceneDrawer", "BODY", "OBSTACLE", "ESTIMATE", "GOAL", "CLOUD", "PSP"]

BODY = (240, 120, 20)        # true body tube: orange
ESTIMATE = (20, 150, 70)     # estimated backbone and tips: green
READING = (200, 30, 200)     # tip sensor readings: magenta
OBSTACLE = (40, 90, 230)     # obstacle spheres: blue
CLOUD = (20, 190, 230)       # sensed obstacle points: cyan
GOAL = (220, 20, 40)         # goal and its tolerance: red
PSP = (245, 215, 30)         # points subjected to potentials: yellow
V_GOAL = (230, 60, 60)       # attractive velocity
V_OBS = (130, 50, 200)       # repulsive velocity
CONTACT = (90, 90, 90)       # closest body/obstacle pair; red while the safety filter acts
FILTERED = (255, 0, 0)

#: The body is translucent so that the estimated backbone, tips and PSPs inside it show.
BODY_OPACITY = 0.6
#: An arrow is as long as the distance its velocity covers in this time [s].
ARROW_SECONDS = 0.6


class SceneDrawer:
    """The scene nodes of the view and their per-frame update.

    Args:
        server: a ``viser.ViserServer``.
        robot: the :class:`continuum_nav.Robot`.
        obstacle_radii: (K,) sphere radii [m].
        tolerance: goal tolerance [m] (radius of the translucent goal sphere).
        psp_sigmas: body coordinates of the PSPs (``Navigator.psp_sigmas``).
        on_goal: called with the new goal (3,) when the user drags the goal gizmo; None: the
            goal is not draggable (replay).
        on_obstacle: called with (k, centre (3,)) when the user drags obstacle k; None: fixed.
        point_obstacles: the obstacles are sensed as points; their spheres are drawn translucent.
    """

    def __init__(self, server: Any, robot: Any, obstacle_radii: np.ndarray, tolerance: float,
                 psp_sigmas: np.ndarray, on_goal: Callable[[np.ndarray], None] | None = None,
                 on_obstacle: Callable[[int, np.ndarray], None] | None = None,
                 point_obstacles: bool = False, points_per_segment: int = 20):
        self.server = server
        self.robot = robot
        self.scene = server.scene
        n = robot.n_segments
        self.sig = np.asarray(robot.backbone_sigmas(points_per_segment), dtype=np.float64)
        self.psp = np.asarray(psp_sigmas, dtype=np.float64)
        self.tube = TubeMesh(np.asarray(robot.radii)[segment_of(self.sig, n)])
        self.dragging: set[int] = set()
        self.goal_dragging = False
        sc = self.scene
        length = float(np.sum(robot.lengths))
        self.length = length

        sc.set_up_direction("+z")
        sc.configure_default_lights(True, cast_shadow=False)  # shadows cost the browser a render pass
        # looking at the workspace from the front right, a little above the tip
        server.initial_camera.position = (0.75 * length, -1.15 * length, 0.8 * length)
        server.initial_camera.look_at = (0.0, 0.0, 0.5 * length)
        sc.add_grid("/floor", width=3 * length, height=3 * length, cell_size=0.02, section_size=0.1,
                    plane="xy", fade_distance=20 * length)
        sc.add_frame("/base", axes_length=0.25 * length, axes_radius=0.006 * length)

        q0 = np.zeros(robot.n_tendons)
        poses = np.asarray(robot.pose(q0, self.sig))
        self.body = sc.add_mesh_simple("/robot/body", self.tube.vertices(poses), self.tube.faces, color=BODY,
                                       opacity=BODY_OPACITY, side="double", cast_shadow=False, receive_shadow=False)
        self.estimate = sc.add_line_segments("/robot/estimate", self._polyline(poses[:, :3, 3]), ESTIMATE,
                                             thickness=3.0, thickness_units="screen")
        tip_size = 0.9 * float(np.max(robot.radii))
        self.tips_true = sc.add_point_cloud("/robot/tips_true", np.zeros((n, 3)), BODY, point_size=tip_size,
                                            point_shape="circle")
        self.tips_est = sc.add_point_cloud("/robot/tips_est", np.zeros((n, 3)), ESTIMATE, point_size=0.6 * tip_size,
                                           point_shape="circle")
        self.readings = sc.add_point_cloud("/robot/readings", np.zeros((n, 3)), READING, point_size=0.5 * tip_size,
                                           point_shape="diamond")
        self.psps = sc.add_point_cloud("/robot/psp", np.zeros((self.psp.size, 3)), PSP, point_size=0.35 * tip_size,
                                       point_shape="circle")

        self.goal = sc.add_transform_controls("/goal", scale=0.25 * length, disable_rotations=True,
                                              depth_test=False, visible=on_goal is not None)
        self.goal_marker = sc.add_icosphere("/goal_marker", radius=max(0.002, 0.25 * tolerance), color=GOAL)
        self.goal_tol = sc.add_icosphere("/goal_marker/tolerance", radius=tolerance, color=GOAL, opacity=0.25,
                                         cast_shadow=False, receive_shadow=False)
        if on_goal is not None:
            @self.goal.on_update
            def _(event: Any) -> None:
                self.goal_dragging = event.phase != "end"
                p = np.asarray(event.target.position, dtype=np.float64)
                self.goal_marker.position = p
                on_goal(p)

        self.obstacles: list[Any] = []
        self.obstacle_balls: list[Any] = []
        for k, r in enumerate(np.asarray(obstacle_radii, dtype=np.float64)):
            # the sphere is its own node (it is drawn in replay too); the gizmo only in live mode
            ball = sc.add_icosphere(f"/obstacles/{k}", radius=float(r), color=OBSTACLE,
                                    opacity=0.35 if point_obstacles else None, subdivisions=4)
            self.obstacle_balls.append(ball)
            if on_obstacle is None:
                continue
            ctrl = sc.add_transform_controls(f"/obstacle_gizmos/{k}", scale=max(1.6 * float(r), 0.15 * length),
                                             disable_rotations=True, depth_test=False)

            def _cb(event: Any, k: int = k) -> None:
                if event.phase == "end":
                    self.dragging.discard(k)
                else:
                    self.dragging.add(k)
                p = np.asarray(event.target.position, dtype=np.float64)
                self.obstacle_balls[k].position = p
                on_obstacle(k, p)

            ctrl.on_update(_cb)
            self.obstacles.append(ctrl)
        self._cloud_sent: np.ndarray | None = None
        self._last_key: tuple[Any, ...] | None = None
        self.cloud = sc.add_point_cloud("/sensed/points", np.zeros((1, 3)), CLOUD, point_size=0.004,
                                        point_shape="circle", visible=False)
        self.v_goal = sc.add_arrows("/vectors/goal", np.zeros((1, 2, 3)), V_GOAL, shaft_radius=0.0015,
                                    head_radius=0.004, head_length=0.008, visible=False)
        self.v_obs = sc.add_arrows("/vectors/obstacle", np.zeros((1, 2, 3)), V_OBS, shaft_radius=0.0015,
                                   head_radius=0.004, head_length=0.008, visible=False)
        self.contact = sc.add_line_segments("/vectors/contact", np.zeros((1, 2, 3)), CONTACT, thickness=2.0,
                                            thickness_units="screen", visible=False)

    def _key(self, f: Frame, cloud: np.ndarray | None) -> tuple[Any, ...]:
        """What a drawn frame depends on (to skip redrawing an unchanged one)."""
        return (f.tick, f.q_true.tobytes(), f.q_est.tobytes(), f.goal.tobytes(), f.spheres.tobytes(),
                f.cloud.shape, None if cloud is None else cloud.shape, f.ready, tuple(sorted(self.dragging)),
                self.goal_dragging)

    @staticmethod
    def _polyline(p: np.ndarray) -> np.ndarray:
        return np.stack([p[:-1], p[1:]], axis=1)

    def draw(self, f: Frame, cloud_display: np.ndarray | None = None) -> None:
        """Update every node from frame ``f``. ``cloud_display``: points to show instead of the
        sensed ones (e.g. the whole sampled surface)."""
        key = self._key(f, cloud_display)
        if key == self._last_key:  # nothing moved (paused): send nothing
            return
        self._last_key = key
        r = self.robot
        poses = np.asarray(r.pose(f.q_true, self.sig))
        est = np.asarray(r.position(f.q_est, self.sig))
        psp = np.asarray(r.position(f.q_est, self.psp))
        n = r.n_segments
        tip_idx = np.searchsorted(self.sig, np.arange(1, n + 1) - 1e-9)
        with self.server.atomic():
            self.body.vertices = self.tube.vertices(poses)
            self.estimate.points = self._polyline(est).astype(np.float32)
            self.tips_true.points = poses[tip_idx, :3, 3].astype(np.float32)
            self.tips_est.points = est[tip_idx].astype(np.float32)
            ok = np.all(np.isfinite(f.readings), axis=1)
            self.readings.visible = bool(ok.any())
            if ok.any():
                self.readings.points = f.readings[ok].astype(np.float32)
            self.psps.points = psp.astype(np.float32)
            self.psps.visible = f.ready
            if not self.goal_dragging:
                self.goal.position = f.goal
                self.goal_marker.position = f.goal
            for k, ball in enumerate(self.obstacle_balls):
                if k < f.spheres.shape[0] and k not in self.dragging:
                    ball.position = f.spheres[k, :3]
                    if self.obstacles:
                        self.obstacles[k].position = f.spheres[k, :3]
            pts = f.cloud if cloud_display is None else cloud_display
            self.cloud.visible = pts.shape[0] > 0
            # a static cloud is sent once, not every frame
            if pts.shape[0] and not (self._cloud_sent is not None and self._cloud_sent.shape == pts.shape
                                     and np.array_equal(self._cloud_sent, pts)):
                self.cloud.points = pts.astype(np.float32)
                self._cloud_sent = np.array(pts, copy=True)
            info = f.info
            if info is None:
                self.v_goal.visible = self.v_obs.visible = self.contact.visible = False
                return
            tip = est[tip_idx[-1]]
            self.v_goal.points = arrow_segments(tip, info["v_goal"], ARROW_SECONDS).astype(np.float32)
            self.v_goal.visible = True
            c = info.get("contact")
            if c is None:
                self.v_obs.visible = self.contact.visible = False
                return
            body, surface = np.asarray(c["body"]), np.asarray(c["surface"])
            v = np.asarray(info["v_obs"])
            self.v_obs.visible = bool(np.linalg.norm(v) > 0)
            self.v_obs.points = arrow_segments(body, v, ARROW_SECONDS).astype(np.float32)
            self.contact.points = np.stack([body, surface])[None].astype(np.float32)
            self.contact.colors = np.tile(np.array(FILTERED if info.get("filtered") else CONTACT, dtype=np.uint8), (1, 2, 1))
            self.contact.visible = True
