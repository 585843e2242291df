"""The viewer process: a viser server, a scene, a panel and the frame loop.

:func:`open_live`, :func:`open_replay` and :func:`open_bench` build a :class:`Viewer`;
:meth:`Viewer.run` draws frames at :data:`FPS` until :meth:`Viewer.stop` (or Ctrl-C in the
command). Per frame the live loop advances ``speed * dt_frame / dt`` ticks in one chunk
(:meth:`~.live.LiveLoop.advance`), then the scene is redrawn once; the plots are refreshed every
:data:`PLOT_EVERY` frames.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import _core
from .live import LiveLoop
from .panels import LivePanel, ReplayPanel
from .replay import Replay, bench_cases, load_bench_case
from .scene import SceneDrawer

__all__ = ["Viewer", "open_live", "open_replay", "open_bench", "FPS", "MAX_TICKS_PER_FRAME"]

#: Target frame rate [1/s].
FPS = 30.0
#: Most ticks simulated per frame (keeps the page responsive at high speed).
MAX_TICKS_PER_FRAME = 200
#: A frame never simulates more wall-clock time than this many frame periods: when the machine
#: cannot keep up, the simulation runs slower than asked instead of the frame rate collapsing
#: (catching up would make the next frame slower still).
MAX_CATCH_UP = 1.5
#: Plots are refreshed every this many frames.
PLOT_EVERY = 5
METHODS = tuple(_core.METHODS)  # the core's method names (the default navigator included)


def _server(host: str, port: int) -> Any:
    import viser

    return viser.ViserServer(host=host, port=port, verbose=False)


class Viewer:
    """A running view: ``server`` (viser), ``drawer`` (:class:`~.scene.SceneDrawer`), ``panel``
    and a ``step`` callable that advances the model by one frame and returns the frame to draw."""

    def __init__(self, server: Any, drawer: SceneDrawer, panel: Any, step: Callable[[float], Any],
                 cloud: Callable[[Any], np.ndarray | None] = lambda f: None):
        self.server = server
        self.drawer = drawer
        self.panel = panel
        self._step = step
        self._cloud = cloud
        self._stop = threading.Event()
        self.frames = 0
        self.frame_times: list[float] = []
        self._stamps: list[float] = []

    @property
    def url(self) -> str:
        host = self.server.get_host()
        shown = "127.0.0.1" if host in ("", "0.0.0.0", "::") else host
        return f"http://{shown}:{self.server.get_port()}"

    def render(self, wall_dt: float) -> float:
        """One frame: advance by ``wall_dt`` [s] of wall-clock time, redraw. Returns its cost [s]."""
        t0 = time.perf_counter()
        f = self._step(wall_dt)
        self.drawer.draw(f, self._cloud(f))
        self._stamps.append(t0)
        if len(self._stamps) > 30:
            del self._stamps[0]
        self.panel.fps = (len(self._stamps) - 1) / (self._stamps[-1] - self._stamps[0]) if len(self._stamps) > 1 else 0.0
        self.panel.refresh(f, plots=self.frames % PLOT_EVERY == 0)
        self.frames += 1
        cost = time.perf_counter() - t0
        self.frame_times.append(cost)
        if len(self.frame_times) > 1000:
            del self.frame_times[:500]
        return cost

    def run(self, fps: float = FPS) -> None:
        """Draw frames until :meth:`stop` (blocks)."""
        period = 1.0 / fps
        last = due = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            self.render(min(now - last, MAX_CATCH_UP * period))
            last = now
            # fixed schedule (so the mean rate is fps, whatever the wait's granularity); a frame
            # that overran restarts the schedule instead of being followed by a burst
            due = max(due + period, time.perf_counter() - period)
            spare = due - time.perf_counter()
            if spare > 0:
                self._stop.wait(spare)

    def stop(self) -> None:
        """End :meth:`run` and shut the server down."""
        self._stop.set()
        self.server.stop()


def open_live(scenario: Any, host: str = "127.0.0.1", port: int = 8080, method: str | None = None,
              seed: int | None = None, playing: bool = True) -> Viewer:
    """A live view of ``scenario`` (a :class:`continuum_nav.Scenario`)."""
    loop = LiveLoop(scenario, method=method, seed=seed)
    server = _server(host, port)
    drawer = SceneDrawer(server, loop.robot, loop.obstacle_radii, loop.tolerance, loop.psp_sigmas,
                         on_goal=loop.set_goal, on_obstacle=loop.place_obstacle, point_obstacles=loop.point_model)
    panel = LivePanel(server, loop, METHODS, playing=playing)
    acc = [0.0]

    def step(wall_dt: float) -> Any:
        if panel.pending:
            n, panel.pending = min(panel.pending, MAX_TICKS_PER_FRAME), max(0, panel.pending - MAX_TICKS_PER_FRAME)
            loop.advance(n)
        elif panel.playing:
            acc[0] += panel.speed * wall_dt / loop.dt
            n = min(int(acc[0]), MAX_TICKS_PER_FRAME)
            acc[0] = min(acc[0] - n, 1.0)
            loop.advance(n)
        return loop.frame()

    v = Viewer(server, drawer, panel, step)
    v.loop = loop  # type: ignore[attr-defined]
    return v


def _replay_viewer(server: Any, replay: Replay, panel_kwargs: dict[str, Any], playing: bool) -> Viewer:
    holder: dict[str, Any] = {}

    def new_drawer(rep: Replay) -> SceneDrawer:
        old = holder.get("drawer")
        if old is not None:  # a new case may have other obstacles: rebuild the scene nodes
            server.scene.reset()
        d = SceneDrawer(server, rep.robot, rep.spheres[0, :, 3] if rep.spheres.shape[1] else np.zeros(0),
                        float(rep.scenario.goal_tolerance), rep.navigator.psp_sigmas, point_obstacles=rep.point_model)
        holder["drawer"] = d
        if "viewer" in holder:
            holder["viewer"].drawer = d
        return d

    drawer = new_drawer(replay)
    panel = ReplayPanel(server, replay, on_replay=new_drawer, playing=playing, **panel_kwargs)
    acc = [0.0]

    def step(wall_dt: float) -> Any:
        rep = panel.replay
        if panel.playing:
            acc[0] += panel.speed * wall_dt / float(rep.scenario.dt)
            n = int(acc[0])
            acc[0] -= n
            i = panel.tick + n
            if i >= rep.n_ticks - 1:
                i = rep.n_ticks - 1
                panel._toggle()  # stop at the end
            if n:
                panel.show_tick(i)
        return rep.frame(panel.tick)

    v = Viewer(server, drawer, panel, step, cloud=lambda f: panel.replay.surface_points(f.tick))
    holder["viewer"] = v
    return v


def open_replay(run_dir: str | Path, host: str = "127.0.0.1", port: int = 8080, playing: bool = True) -> Viewer:
    """A replay of a ``continuum-nav run`` output folder (raises ReplayError for a bad one)."""
    from .replay import load_run_dir

    replay = load_run_dir(run_dir)
    return _replay_viewer(_server(host, port), replay, {}, playing)


def open_bench(bench_dir: str | Path, host: str = "127.0.0.1", port: int = 8080, playing: bool = True,
               case: str | None = None) -> Viewer:
    """A benchmark folder: a picker over its cases; the first (or ``case``, "name / method" or
    "name") is re-simulated and replayed first."""
    from .replay import ReplayError

    cases = bench_cases(bench_dir)
    first = cases[0]
    if case is not None:
        match = [c for c in cases if c.label.startswith(case) or c.case == case]
        if not match:
            raise ReplayError(f"--case: no case {case!r} in {bench_dir}")
        first = match[0]
    replay, warning = load_bench_case(bench_dir, first)
    v = _replay_viewer(_server(host, port), replay,
                       {"cases": cases, "load_case": lambda row: load_bench_case(bench_dir, row)}, playing)
    if warning:
        v.panel.message = warning
    return v
