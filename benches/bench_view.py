"""Update rate of the browser 3D view (continuum-nav view): 3-segment robot, 5000-point cloud.

The scenario is the built-in ``cluttered-points`` with 1667 surface points per sphere (5001
points) and an obstacle range of 1 m, so that every tick the navigator gets, and every frame
the scene draws, the whole 5001-point cloud. Two measurements:

1. per-frame cost: ``Viewer.render`` back to back at 1x real time (about 3.3 ticks per frame),
   median / p99 over the frames, and the frame rate that cost allows;
2. achieved rate: the viewer's own 30 fps loop for a few seconds, frames drawn per second,
   with a headless Chromium page connected when ``chromium`` is installed (so the messages are
   really sent; the browser renders with SwiftShader on the CPU, sharing the cores).

Run: python benches/bench_view.py [--seconds 6] [--no-browser]
"""

from __future__ import annotations

import argparse
import platform
import shutil
import subprocess
import tempfile
import threading
import time

import numpy as np

import continuum_nav as cn
from continuum_nav.view.app import FPS, open_live


def scenario() -> cn.Scenario:
    d = cn.scenarios.get("cluttered-points").to_dict()
    d["sensor"] = {**d["sensor"], "points_per_obstacle": 1667, "obstacle_range": 1.0}
    return cn.Scenario.from_dict(d)


def browser(url: str, seconds: float) -> subprocess.Popen | None:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        return None
    profile = tempfile.mkdtemp(prefix="cn-view-bench-")
    return subprocess.Popen(
        [exe, "--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         f"--user-data-dir={profile}", "--window-size=1000,700", "--remote-debugging-port=0", url],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0, help="duration of each measurement [s]")
    ap.add_argument("--no-browser", action="store_true", help="measure without a connected page")
    args = ap.parse_args()

    sc = scenario()
    viewer = open_live(sc, port=0, playing=True)
    loop = viewer.loop  # type: ignore[attr-defined]
    proc = None if args.no_browser else browser(viewer.url, args.seconds)
    try:
        deadline = time.time() + 20
        while proc is not None and not viewer.server.get_clients() and time.time() < deadline:
            time.sleep(0.2)
        clients = len(viewer.server.get_clients())
        loop.advance(300)  # past the estimator's convergence, so the navigator runs every tick
        # 1. back-to-back frames at 1x real time (each advances 1/FPS s of simulated time)
        costs, ticks0, t_end = [], loop.tick, time.perf_counter() + args.seconds
        while time.perf_counter() < t_end:
            costs.append(viewer.render(1.0 / FPS))
        ticks = loop.tick - ticks0
        c = np.array(costs) * 1e3
        points = viewer.drawer.cloud.points.shape[0]
        # 2. the viewer's own loop at FPS
        frames0, tick1 = viewer.frames, loop.tick
        viewer.frame_times.clear()
        th = threading.Thread(target=viewer.run, daemon=True)
        t0 = time.perf_counter()
        th.start()
        time.sleep(args.seconds)
        viewer._stop.set()
        th.join()
        elapsed = time.perf_counter() - t0
        achieved = (viewer.frames - frames0) / elapsed
        c2 = np.array(viewer.frame_times) * 1e3
        sim_rate = (loop.tick - tick1) * loop.dt / elapsed
    finally:
        viewer.stop()
        if proc is not None:
            proc.terminate()
            proc.wait(10)
    print(f"machine: {platform.processor() or platform.machine()}, {platform.python_implementation()} {platform.python_version()}")
    print(f"scene: {loop.n} segments, {points} cloud points drawn per frame, browser clients: {clients}")
    print(f"per-frame cost over {c.size} frames ({ticks / c.size:.2f} ticks/frame): "
          f"median {np.median(c):.2f} ms, p99 {np.percentile(c, 99):.2f} ms, max {c.max():.2f} ms "
          f"-> {1e3 / np.median(c):.0f} frames/s possible")
    print(f"viewer loop at {FPS:.0f} fps target: {achieved:.1f} frames/s achieved, "
          f"simulated {sim_rate:.2f} s per wall-clock s; frame cost median {np.median(c2):.2f} ms, "
          f"p99 {np.percentile(c2, 99):.2f} ms")


if __name__ == "__main__":
    main()
