"""The GUI panels of the 3D view: live controls (:class:`LivePanel`), replay controls
(:class:`ReplayPanel`) and the live plots they share (:class:`Plots`).

Panels only translate GUI events into calls on the loop (:class:`~.live.LiveLoop`) or the
replay cursor; the viewer's frame loop (:mod:`.app`) reads ``playing``, ``speed`` and friends.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np

from .frame import Frame

__all__ = ["Plots", "LivePanel", "ReplayPanel", "status_markdown"]

#: Plotted clearance is clipped to this [mm] so that +inf (no obstacle) stays drawable.
CLEARANCE_CLIP_MM = 200.0
#: Seconds of history in the live plots.
PLOT_WINDOW_S = 10.0
#: Points per plotted series (the history is decimated to this).
PLOT_POINTS = 300

_TENDON_COLOURS = ("#e6550d", "#fd8d3c", "#fdae6b", "#31a354", "#74c476", "#a1d99b", "#3182bd", "#6baed6", "#9ecae1")


def status_markdown(f: Frame, method: str, extra: str = "", fps: float = 0.0) -> str:
    """The status lines under the controls (time, estimator, clearance, tip error, filter)."""
    clr = "none" if not math.isfinite(f.clearance) else f"{f.clearance * 1e3:.1f} mm"
    filt = "active" if (f.info or {}).get("filtered") else "idle"
    est = "ready" if f.ready else f"converging ({f.active_segments} segment{'s' * (f.active_segments != 1)})"
    lines = [f"**t** = {f.t:.2f} s (tick {f.tick}), method **{method}**",
             f"estimator: {est}",
             f"clearance: **{clr}**{' (collision)' if f.clearance < 0 else ''}, tip error: **{f.tip_error * 1e3:.1f} mm**",
             f"safety filter: **{filt}**",
             f"view: {5 * round(fps / 5):.0f} frames/s"]
    if extra:
        lines.append(extra)
    return "  \n".join(lines)


def _set_text(handle: Any, text: str) -> None:
    """Send markdown only when it changed (the page re-renders on every update)."""
    if handle.content != text:
        handle.content = text


class Plots:
    """Two uPlot charts: clearance and tip error [mm]; tendon rates [mm/s]."""

    def __init__(self, gui: Any, n_tendons: int):
        empty = np.zeros(2)
        self.n3 = n_tendons
        x_scale = {"x": {"time": False}}
        self.err = gui.add_uplot(
            (empty, empty, empty),
            ({"label": "t [s]"}, {"label": "clearance [mm]", "stroke": "#3060e0", "width": 1.5},
             {"label": "tip error [mm]", "stroke": "#e03030", "width": 1.5}),
            title="clearance, tip error [mm]", scales=x_scale, aspect=1.6)
        rates: list[dict[str, Any]] = [{"label": "t [s]"}]
        rates += [{"label": f"u{j}", "stroke": _TENDON_COLOURS[j % len(_TENDON_COLOURS)], "width": 1.0} for j in range(n_tendons)]
        self.rates = gui.add_uplot(tuple([empty] * (n_tendons + 1)), tuple(rates),
                                   title="tendon rates [mm/s]", scales=x_scale, aspect=1.6, legend={"show": False})

    def update(self, t: np.ndarray, clearance: np.ndarray, tip_error: np.ndarray, u: np.ndarray) -> None:
        """Series over time t (L,) [s]: clearance, tip error (L,) [m], rates (L, 3N) [m/s]."""
        if t.size < 2:
            return
        step = max(1, t.size // PLOT_POINTS)
        idx = np.arange(t.size - 1, -1, -step)[::-1]
        c = np.minimum(np.where(np.isfinite(clearance[idx]), clearance[idx] * 1e3, CLEARANCE_CLIP_MM), CLEARANCE_CLIP_MM)
        self.err.data = (t[idx], c, tip_error[idx] * 1e3)
        self.rates.data = (t[idx], *[u[idx, j] * 1e3 for j in range(self.n3)])


def _log_slider(gui: Any, label: str, value: float, lo: float, hi: float, on: Callable[[float], None], hint: str) -> Any:
    """A slider over log10(value); ``on`` gets the value itself."""
    v = math.log10(value) if value > 0 else lo
    s = gui.add_slider(label, min=lo, max=hi, step=0.05, initial_value=float(np.clip(v, lo, hi)), hint=hint)
    s.on_update(lambda _e: on(10.0 ** s.value))
    return s


class LivePanel:
    """Controls of the live mode, wired to a :class:`~.live.LiveLoop`.

    Attributes read by the frame loop: ``playing`` (bool), ``speed`` (simulated seconds per
    wall-clock second), ``pending`` (ticks asked for by the step buttons).
    """

    #: (key, label, min, max, step, scale to SI) of the linear navigator sliders.
    LINEAR = (("gain", "attraction gain k [1/s]", 0.2, 10.0, 0.1, 1.0),
              ("max_tip_speed", "max tip speed [mm/s]", 5.0, 200.0, 1.0, 1e-3),
              ("rb", "magnetic r_b [mm]", 5.0, 120.0, 1.0, 1e-3),
              ("rho0", "electric rho_0 [mm]", 5.0, 120.0, 1.0, 1e-3),
              ("max_repulsive_speed", "max repulsive speed [mm/s]", 5.0, 200.0, 1.0, 1e-3),
              ("barrier_distance", "safety filter distance [mm] (0: off)", 0.0, 60.0, 0.5, 1e-3))
    #: (key, label, log10 min, log10 max) of the logarithmic navigator sliders.
    LOG = (("c", "magnetic gain c [log10 m^4/s]", -8.0, -4.0), ("eta", "electric gain eta [log10 m^4/s]", -8.0, -4.0))

    def __init__(self, server: Any, loop: Any, methods: Sequence[str], playing: bool = True):
        self.loop = loop
        self.playing = playing
        self.speed = 1.0
        self.fps = 0.0
        self._plotted: Any = None
        self.pending = 0
        self.message = ""
        gui = server.gui
        with gui.add_folder("Simulation"):
            self.play = gui.add_button("Pause" if playing else "Play", color="green")
            self.play.on_click(lambda _e: self._toggle())
            row_step = gui.add_button("Step (1 tick)")
            row_step.on_click(lambda _e: self._step(1))
            step_s = gui.add_button("Step 1 s")
            step_s.on_click(lambda _e: self._step(max(1, round(1.0 / loop.dt))))
            reset = gui.add_button("Reset", color="red")
            reset.on_click(lambda _e: self._reset())
            sp = gui.add_slider("speed [x real time]", min=0.1, max=4.0, step=0.1, initial_value=1.0)
            sp.on_update(lambda _e: setattr(self, "speed", float(sp.value)))
            self.method = gui.add_dropdown("method", options=tuple(methods), initial_value=loop.method)
            self.method.on_update(lambda _e: self._call(loop.set_method, self.method.value))
        with gui.add_folder("Goal and obstacles"):
            gui.add_markdown("Drag the gizmos in the scene to move the goal and the obstacles.")
            if len(loop.goals) > 1:
                goals = tuple(f"goal {i}: ({', '.join(f'{v * 1e3:.0f}' for v in g)}) mm" for i, g in enumerate(loop.goals))
                gsel = gui.add_dropdown("scenario goal", options=goals, initial_value=goals[0])
                gsel.on_update(lambda _e: loop.set_goal(loop.goals[goals.index(gsel.value)]))
            if loop.goal_scripted:
                follow = gui.add_button("Follow the scenario's moving goal")
                follow.on_click(lambda _e: loop.follow_scenario_goal())
            restore = gui.add_button("Restore scenario obstacles")
            restore.on_click(lambda _e: loop.restore_obstacles())
        with gui.add_folder("Navigator gains", expand_by_default=False):
            for key, label, lo, hi, step, scale in self.LINEAR:
                if key not in loop.gains:
                    continue
                s = gui.add_slider(label, min=lo, max=hi, step=step,
                                   initial_value=float(np.clip(loop.gains[key] / scale, lo, hi)))
                s.on_update(lambda _e, s=s, key=key, scale=scale: self._call(loop.set_gain, key, float(s.value) * scale))
            for key, label, lo, hi in self.LOG:
                if key in loop.gains:
                    _log_slider(gui, label, float(loop.gains[key]), lo, hi, self._gain_setter(key), f"{key} = 10^slider")
        with gui.add_folder("Estimator (applied on Reset)", expand_by_default=False):
            e = loop.estimator
            _log_slider(gui, "process noise Q [log10 m^2]", e["process_noise"], -14.0, -6.0,
                        lambda v: self._call(loop.set_estimator, "process_noise", v), "variance per tendon per tick")
            _log_slider(gui, "measurement noise R [log10 m^2]", e["measurement_noise"], -10.0, -4.0,
                        lambda v: self._call(loop.set_estimator, "measurement_noise", v), "variance per coordinate")
            th = gui.add_slider("threshold delta [mm]", min=0.2, max=10.0, step=0.1,
                                initial_value=float(np.clip(e["threshold"] * 1e3, 0.2, 10.0)))
            th.on_update(lambda _e: self._call(loop.set_estimator, "threshold", float(th.value) * 1e-3))
        with gui.add_folder("Sensors", expand_by_default=False):
            s = loop.sensor
            nz = gui.add_slider("tip noise sigma [mm]", min=0.0, max=5.0, step=0.05, initial_value=float(np.clip(s["noise"] * 1e3, 0, 5)))
            nz.on_update(lambda _e: self._call(loop.set_sensor, "noise", float(nz.value) * 1e-3))
            dr = gui.add_slider("tip dropout [probability]", min=0.0, max=0.9, step=0.01, initial_value=float(np.clip(s["dropout"], 0, 0.9)))
            dr.on_update(lambda _e: self._call(loop.set_sensor, "dropout", float(dr.value)))
            ol = gui.add_slider("tip outliers [probability]", min=0.0, max=0.5, step=0.01, initial_value=float(np.clip(s["outlier_rate"], 0, 0.5)))
            ol.on_update(lambda _e: self._call(loop.set_sensor, "outlier_rate", float(ol.value)))
            rg = gui.add_slider("obstacle range [mm]", min=5.0, max=300.0, step=1.0,
                                initial_value=float(np.clip(s["obstacle_range"] * 1e3, 5, 300)))
            rg.on_update(lambda _e: self._call(loop.set_sensor, "obstacle_range", float(rg.value) * 1e-3))
        self.status = gui.add_markdown("")
        self.plots = Plots(gui, loop.n3)

    def _gain_setter(self, key: str) -> Callable[[float], None]:
        return lambda v: self._call(self.loop.set_gain, key, v)

    def _call(self, fn: Callable[..., Any], *args: Any) -> None:
        try:
            fn(*args)
            self.message = ""
        except ValueError as e:  # a value the core rejects: say so, keep running
            self.message = f"rejected: {e}"

    def _toggle(self) -> None:
        self.playing = not self.playing
        self.play.label = "Pause" if self.playing else "Play"

    def _step(self, ticks: int) -> None:
        if self.playing:
            self._toggle()
        self.pending += int(ticks)

    def _reset(self) -> None:
        self.pending = 0
        self.loop.reset()

    def refresh(self, f: Frame, plots: bool) -> None:
        """Status text (every frame) and the plots (when ``plots``)."""
        _set_text(self.status, status_markdown(f, self.loop.method, self.message, self.fps))
        if plots and f.tick != self._plotted:
            self._plotted = f.tick
            t, c, e, u = self.loop.history.arrays()
            keep = t >= t[-1] - PLOT_WINDOW_S if t.size else slice(None)
            self.plots.update(t[keep], c[keep], e[keep], u[keep])


class ReplayPanel:
    """Timeline controls of a replay; optionally a benchmark case picker.

    Attributes read by the frame loop: ``playing``, ``speed``, ``tick`` (the tick shown),
    ``replay`` (the current :class:`~.replay.Replay`; replaced by the case picker).
    """

    def __init__(self, server: Any, replay: Any, cases: Sequence[Any] | None = None,
                 load_case: Callable[[Any], tuple[Any, str | None]] | None = None,
                 on_replay: Callable[[Any], Any] | None = None, playing: bool = True):
        self.server = server
        self.replay = replay
        self.playing = playing
        self.speed = 1.0
        self.fps = 0.0
        self._plotted: Any = None
        self.tick = 0
        self.message = ""
        self.on_replay = on_replay
        gui = server.gui
        if cases:
            with gui.add_folder("Benchmark case"):
                labels = tuple(c.label for c in cases)
                self.case = gui.add_dropdown("case / method", options=labels, initial_value=replay.label if replay.label in labels else labels[0])
                load = self.load_button = gui.add_button("Load and replay")

                def _load(_e: Any) -> None:
                    row = cases[labels.index(self.case.value)]
                    try:
                        rep, warn = load_case(row) if load_case else (None, None)
                    except Exception as e:  # a case that fails to rebuild: tell, keep the current one
                        self.message = f"cannot load {row.case}: {type(e).__name__}: {e}"
                        return
                    self.message = warn or ""
                    self.set_replay(rep)

                load.on_click(_load)
        with gui.add_folder("Replay"):
            self.title = gui.add_markdown(f"**{replay.label}**")
            self.play = gui.add_button("Pause" if playing else "Play", color="green")
            self.play.on_click(lambda _e: self._toggle())
            self.timeline = gui.add_slider("time [s]", min=0.0, max=max(float(replay.t[-1]), 1e-3),
                                           step=float(replay.scenario.dt), initial_value=0.0)
            self.timeline.on_update(lambda _e: self._seek(float(self.timeline.value)))
            sp = gui.add_slider("speed [x real time]", min=0.1, max=8.0, step=0.1, initial_value=1.0)
            sp.on_update(lambda _e: setattr(self, "speed", float(sp.value)))
        self.status = gui.add_markdown("")
        self.plots = Plots(gui, replay.q_true.shape[1])
        self._programmatic = False

    def set_replay(self, rep: Any) -> None:
        self.replay = rep
        self.tick = 0
        self.title.content = f"**{rep.label}**"
        self._programmatic = True
        self.timeline.max = max(float(rep.t[-1]), 1e-3)
        self.timeline.step = float(rep.scenario.dt)
        self.timeline.value = 0.0
        self._programmatic = False
        if self.on_replay is not None:
            self.on_replay(rep)

    def _toggle(self) -> None:
        self.playing = not self.playing
        self.play.label = "Pause" if self.playing else "Play"

    def _seek(self, t: float) -> None:
        if self._programmatic:
            return
        self.tick = int(np.searchsorted(self.replay.t, t - 1e-9))

    def show_tick(self, i: int) -> None:
        """Move the timeline slider to tick i (while playing), without seeking back."""
        self.tick = i
        self._programmatic = True
        self.timeline.value = float(self.replay.t[i])
        self._programmatic = False

    def refresh(self, f: Frame, plots: bool) -> None:
        _set_text(self.status, status_markdown(f, self.replay.method, self.message, self.fps))
        if plots and (f.tick, id(self.replay)) != self._plotted:
            self._plotted = (f.tick, id(self.replay))
            r, i = self.replay, f.tick
            lo = int(np.searchsorted(r.t, r.t[i] - PLOT_WINDOW_S))
            self.plots.update(r.t[lo:i + 1], r.clearance[lo:i + 1], r.tip_error[lo:i + 1], r.commands[lo:i + 1])
