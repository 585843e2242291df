"""Cost of one closed-loop tick through every driver of the one loop, side by side in one run.

    python benches/bench_loop.py [--scenario paper-fig11-10] [--repeat 5] [--json OUT]

Per driver, the best of ``--repeat`` runs of the whole scenario, in microseconds per tick:

* ``simulate``: ``cn.simulate`` (the Rust session run to the end, GIL released), recorded and
  metrics only;
* ``Session.step``: the same session stepped once per Python call;
* ``Session.advance``: stepped in chunks of 10 ticks (as the live view asks for them);
* ``LiveLoop.advance``: the live view's loop (chunks of 10 ticks, with its plot history);
* ``python loop``: the same work driven from Python per tick through the bindings (numpy tip
  noise, ``MultistageEKF.step``, ``SphereTracker.update``, ``Supervisor.command``, the plant
  ``q += dt u`` and the clearance metric): what a loop that crosses the FFI several times a tick
  costs.

Ratios against ``simulate`` are printed too; compare them, not the absolute figures, across runs
(the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import continuum_nav as cn
from continuum_nav.view.live import LiveLoop


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _python_loop(sc: cn.Scenario) -> int:
    """The loop's work driven per tick from Python (no metrics beyond the clearance)."""
    d = sc.to_dict()
    robot = sc.robot()
    ekf = sc.estimator()
    nav = sc.navigator()
    tracker = cn.SphereTracker(**d["tracker"])
    sup = cn.Supervisor(ekf.state, sc.dt)
    rng = np.random.default_rng(0)
    q = np.asarray(d["initial"].get("q") or np.zeros(robot.n_tendons), dtype=float)
    lim = np.asarray(robot.tendon_limits)
    u = np.zeros(robot.n_tendons)
    obstacles = d.get("obstacles") or []
    noise = float(d["sensor"]["noise"])
    for k in range(sc.n_ticks):
        spheres = cn.world.spheres_at(obstacles, k * sc.dt)
        y = np.asarray(robot.tips(q)) + rng.standard_normal((robot.n_segments, 3)) * noise
        ekf.step(u, y)
        rows, vel, _ = tracker.update(spheres, sc.dt)
        u, _ = sup.command(ekf, nav, cn.Spheres(rows, velocities=vel))
        cn._core.clearance(robot, q, spheres)
        q = np.clip(q + sc.dt * np.asarray(u), lim[:, 0], lim[:, 1])
    return sc.n_ticks


def _machine() -> str:
    """CPU model and core count (Linux), else the platform's words."""
    try:
        model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or platform.machine()
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{model}, {os.cpu_count()} cores, load {load:.1f}"


def measure(name: str, repeat: int) -> dict:
    sc = cn.scenarios.get(name)
    ticks = cn.simulate(sc, record=False).metrics["ticks"]

    def stepped() -> None:
        s = cn.Session(sc, record=False)
        while s.step():
            pass

    def chunked() -> None:
        s = cn.Session(sc, record=False)
        while s.advance(10):
            pass

    def live() -> None:
        loop = LiveLoop(sc)
        for _ in range(ticks // 10):
            loop.advance(10)

    drivers = {
        "simulate (recorded)": lambda: cn.simulate(sc),
        "simulate (metrics only)": lambda: cn.simulate(sc, record=False),
        "Session.step": stepped,
        "Session.advance(10)": chunked,
        "LiveLoop.advance(10)": live,
        "python loop over the bindings": lambda: _python_loop(sc),
    }
    us = {k: 1e6 * _best(f, repeat) / ticks for k, f in drivers.items()}
    ref = us["simulate (metrics only)"]
    return {
        "scenario": name,
        "ticks": ticks,
        "repeat": repeat,
        "machine": _machine(),
        "us_per_tick": us,
        "ratio_to_simulate": {k: v / ref for k, v in us.items()},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-fig11-10")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    r = measure(a.scenario, a.repeat)
    print(f"{r['scenario']}: {r['ticks']} ticks, best of {r['repeat']} ({r['machine']})")
    print("| driver | us per tick | x simulate |\n| --- | --: | --: |")
    for k, v in r["us_per_tick"].items():
        print(f"| {k} | {v:.1f} | {r['ratio_to_simulate'][k]:.2f} |")
    if a.json:
        a.json.write_text(json.dumps(r, indent=1))


if __name__ == "__main__":
    main()
