"""The navigator's services and run-time parameters (ROS integrator conventions).

Services (std_srvs, relative names):

- ``reset_estimator`` (Trigger): a fresh multistage EKF of the scenario (it initialises again
  from the next readings; zero rates until it is ready), the safe-mode state with it;
- ``reset_health`` (Trigger): clears the estimator's latched health flags
  (``MultistageEKF.reset_health``) and the holds left by internal errors;
- ``pause`` (SetBool): ``data: true`` answers zero rates (the estimator keeps tracking),
  ``false`` resumes.

The goal is set by the ``goal`` topic or, as a service, the ``goal`` parameter (``set_parameters``:
three floats [m]). Parameters set at run time go through the same validation as at start (the
core's, via ``Scenario.from_dict`` and the navigator's setters); a rejected one changes nothing
and its reason is the one-line error. Live: ``navigator.*`` (a new navigator of the new gains,
same goal), ``tracker.*`` (a new tracker), ``goals`` (the first becomes the goal), ``goal``,
``frame_id``, ``publish_every``. The rest (robot, estimator, sensor, dt, ``watchdog_timeout``,
``cameras``, ``camera_sync_timeout``) are read at start: restart the node to change them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from std_srvs.srv import SetBool, Trigger

from .params import OverrideError, apply_overrides, check_goal, split_parameters


__all__ = ["LIVE_PREFIXES", "NavigatorServices"]

#: Scenario keys that take effect at run time (the rest need a restart).
LIVE_PREFIXES = ("navigator.", "tracker.")
LIVE_KEYS = ("goals",)


class NavigatorServices:
    """Creates the services on ``nav.node`` and the run-time parameter callback."""

    def __init__(self, nav: Any):  # a NavigatorNode (which imports this module)
        self.nav = nav
        node = nav.node
        self.srv_reset = node.create_service(Trigger, "reset_estimator", self._reset_estimator)
        self.srv_health = node.create_service(Trigger, "reset_health", self._reset_health)
        self.srv_pause = node.create_service(SetBool, "pause", self._pause)
        node.add_on_set_parameters_callback(self._on_set_parameters)

    def destroy(self) -> None:
        """Removes the services and the parameter callback (a lifecycle cleanup)."""
        node = self.nav.node
        for srv in (self.srv_reset, self.srv_health, self.srv_pause):
            node.destroy_service(srv)
        node.remove_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------------------ services

    def _reset_estimator(self, _req: Any, res: Any) -> Any:
        import continuum_nav as cn

        from .builders import build_estimator

        nav = self.nav
        try:
            nav.ekf = build_estimator(nav.scenario)
            nav.supervisor = cn.Supervisor(nav.ekf.state, nav.dt)
            nav.u_prev = nav.zeros
            nav.info = None
            nav.mode = "hold"
        except Exception as e:  # noqa: BLE001 - a callback never takes the node down
            res.success, res.message = False, f"reset_estimator: {type(e).__name__}: {e}"
            return res
        nav.node.get_logger().info("reset_estimator: a fresh estimator (zero rates until it is ready)")
        res.success, res.message = True, "estimator reset: initialising from the next readings"
        return res

    def _reset_health(self, _req: Any, res: Any) -> Any:
        nav = self.nav
        raised = [k for k, v in nav.ekf.health["flags"].items() if v]
        held = sorted(k for k, v in nav.holds.items() if v.startswith("internal error"))
        try:
            nav.ekf.reset_health()
        except Exception as e:  # noqa: BLE001 - a callback never takes the node down
            res.success, res.message = False, f"reset_health: {type(e).__name__}: {e}"
            return res
        for k in held:
            nav.holds.pop(k, None)
        nav.node.get_logger().info(f"reset_health: cleared {', '.join(raised + held) or 'nothing'}")
        res.success, res.message = True, f"cleared: {', '.join(raised + held) or 'nothing was raised'}"
        return res

    def _pause(self, req: Any, res: Any) -> Any:
        nav = self.nav
        nav.paused = bool(req.data)
        if nav.paused:
            nav.u_prev = nav.zeros
            nav.publish_zero()
        nav.node.get_logger().info("paused (zero rates)" if nav.paused else "resumed")
        res.success, res.message = True, "paused" if nav.paused else "resumed"
        return res

    # ---------------------------------------------------------------------------- parameters

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        try:
            self.apply({p.name: p.value for p in params})
        except (OverrideError, ValueError) as e:
            return SetParametersResult(successful=False, reason=" ".join(str(e).split()))
        except Exception as e:  # noqa: BLE001 - a bug here rejects the change, nothing more
            return SetParametersResult(successful=False, reason=f"{type(e).__name__}: {e}")
        return SetParametersResult(successful=True)

    def apply(self, values: dict[str, Any]) -> None:
        """Validates every value first, then applies them all (or raises and changes nothing).

        Raises:
            OverrideError / ValueError: one line naming the parameter.
        """
        from .builders import build_navigator, first_goal

        nav = self.nav
        settings, overrides = split_parameters(values, defaults={"frame_id": nav.frame, "publish_every": nav.publish_every})
        for name in ("watchdog_timeout", "cameras", "camera_sync_timeout"):
            if name in values:
                raise OverrideError(f"parameter {name}: read at start (restart the node to change it)")
        for name in overrides:
            if not (name.startswith(LIVE_PREFIXES) or name in LIVE_KEYS):
                raise OverrideError(f"parameter {name}: read at start (restart the node to change it); "
                                    f"live: {', '.join(p + '*' for p in LIVE_PREFIXES)}, goals, goal, frame_id, publish_every")
        scenario = apply_overrides(nav.scenario, overrides) if overrides else nav.scenario
        goal = np.asarray(nav.nav.goal, dtype=np.float64)
        if "goals" in overrides:
            goal = first_goal(scenario)
        if settings.get("goal") is not None:
            goal = np.asarray(check_goal(settings["goal"]), dtype=np.float64)
        new_nav = build_navigator(scenario, goal) if any(k.startswith("navigator.") for k in overrides) else None
        # -- everything valid so far; the goal setter is the last check, before anything changes
        if new_nav is not None:
            nav.nav = new_nav
            nav.max_tip_speed = float(new_nav.gains["max_tip_speed"])
        elif not np.array_equal(goal, np.asarray(nav.nav.goal, dtype=np.float64)):
            nav.set_goal(goal)  # ValueError (the core's range) leaves the navigator as it was
        nav.scenario = scenario
        if any(k.startswith("tracker.") for k in overrides):
            nav.reset_world()
        nav.frame = settings["frame_id"]
        nav.publish_every = int(settings["publish_every"])
        nav.node.get_logger().info(f"parameters set: {', '.join(sorted(values))}")
