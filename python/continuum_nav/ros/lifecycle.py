"""The navigator as a managed (lifecycle) node: ``continuum_nav`` on rclpy's ``LifecycleNode``,
driven by the standard ``lifecycle_msgs`` services (``change_state``, ``get_state``, ...) or, run
unmanaged (the CLI's default), configured and activated by itself at start.

States and what the navigator does in each (the ROS 2 managed-node design):

- ``unconfigured``: nothing but the lifecycle and parameter services; parameters set now
  (``set_parameters``) are read at ``configure``.
- ``configure`` -> ``inactive``: the node's parameters are applied to the scenario (the same
  overrides and one-line errors as at start; a bad one fails the transition and the node stays
  unconfigured), the estimator, navigator, subscriptions, publishers, services and watchdog are
  made (:class:`~continuum_nav.ros.navigator_node.NavigatorNode`). Inactive: tip readings are
  tracked by the estimator, views and ``status`` are published, no command.
- ``activate`` -> ``active``: every ``tip_sensors`` message is answered on ``tendon_rates`` and
  ``tendon_rates/array``; the watchdog is armed.
- ``deactivate`` -> ``inactive``: zero rates are published (and acknowledged), then no command.
- ``cleanup`` -> ``unconfigured``: zero rates, then everything made at ``configure`` is removed.
- ``shutdown`` (from any state) -> ``finalized``: zero rates, everything removed; the CLI exits.
- an error in a transition: zero rates, everything removed, back to ``unconfigured``.
"""

from __future__ import annotations

from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

__all__ = ["NavigatorLifecycle"]


class NavigatorLifecycle(LifecycleNode):
    """The lifecycle node whose ``configure`` builds the :class:`NavigatorNode` of ``scenario``.

    Args:
        node_name: the node's name (``continuum_nav``).
        scenario: the scenario before any parameter (configure applies the node's parameters
            to it each time).
        **kwargs: for :class:`rclpy.node.Node` (parameter handling).
    """

    def __init__(self, node_name: str, *, scenario: Any, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        self.base_scenario = scenario
        self.nav: Any = None  # the NavigatorNode while configured
        self.scenario: Any = None
        #: the one-line reason the last configure failed (None: it did not)
        self.error: str | None = None

    @property
    def state_label(self) -> str:
        """``unconfigured``, ``inactive``, ``active``, ``finalized`` (or a transition's label)."""
        return str(self._state_machine.current_state[1])

    # ---------------------------------------------------------------------------- transitions

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        from .navigator_node import NavigatorNode
        from .params import OverrideError, apply_overrides, split_parameters

        declared: dict[str, Any] = self.get_parameters_by_prefix("")  # name -> rclpy Parameter
        params = {name: p.value for name, p in declared.items()}
        try:
            settings, overrides = split_parameters(params)
            scenario = apply_overrides(self.base_scenario, overrides)
            self.nav = NavigatorNode(self, scenario, frame_id=settings["frame_id"], publish_every=settings["publish_every"],
                                     watchdog_timeout=settings["watchdog_timeout"], goal=settings["goal"], active=False,
                                     cameras=settings["cameras"], camera_sync_timeout=settings["camera_sync_timeout"])
        except (OverrideError, ValueError) as e:
            self.error = " ".join(str(e).split())
            self.get_logger().error(f"configure: {self.error}")
            return TransitionCallbackReturn.FAILURE
        self.error = None
        self.scenario = scenario
        self.get_logger().info(f"configured: scenario {scenario.name or '(unnamed)'}, {self.nav.n} segments, "
                               f"method {self.nav.nav.method}, dt {scenario.dt:g} s (inactive: no commands)")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.nav.active = True
        self.get_logger().info("active: answering tip_sensors on tendon_rates")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.nav.deactivate()
        self.get_logger().info("inactive: zero rates sent, no commands")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self.get_logger().info("unconfigured: zero rates sent, navigator removed")
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self.get_logger().info("finalized: zero rates sent")
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._release()
        except Exception as e:  # noqa: BLE001 - already failing: back to unconfigured regardless
            self.get_logger().error(f"error processing: {type(e).__name__}: {e}")
            self.nav = None
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        """Zero rates (acknowledged), then the navigator's entities removed."""
        if self.nav is None:
            return
        nav, self.nav = self.nav, None
        try:
            nav.stop()
        finally:
            nav.destroy()
