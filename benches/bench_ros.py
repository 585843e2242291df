"""The ROS 2 nodes over Fast DDS on this machine at 100 Hz: missed commands and answer latency
(tip_sensors published -> tendon_rates received, measured by the sim node) per executor setup.

    python benches/bench_ros.py                                   # paper-fig11-8, real time, 3 setups
    python benches/bench_ros.py --load 2 --repeat 3               # with 2 busy-loop processes beside
    python benches/bench_ros.py --scenario sinusoid-crossing --duration 120 --setups single
    python benches/bench_ros.py --rate 0                          # lockstep: as fast as the pair runs

Setups (navigator executor / sim loop): ``single`` (SingleThreadedExecutor on both, the sim's
loop spins it until each deadline), ``events`` (rclpy's EventsExecutor on both), ``thread``
(navigator single; the sim's executor spins in a thread of its own and the tick loop waits on
an event). Each run is `continuum-nav ros navigator SCENARIO --executor E` and `continuum-nav ros
sim SCENARIO --rate R --executor E'` as two processes (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
a domain of its own). At ``--rate 1`` an answer later than the next tick is a missed command.
Prints one row per run and writes every run's metrics to --out (JSON).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SETUPS = {"single": ("single", "single"), "events": ("events", "events"), "thread": ("single", "thread")}


def _busy(stop_at: float) -> None:  # a CPU hog: the "busy cores" of the issue
    while time.time() < stop_at:
        pass


def _run(env: dict[str, str], scenario: str, rate: float, duration: float | None, setup: str, out: Path) -> dict:
    nav_ex, sim_ex = SETUPS[setup]
    cmd = [sys.executable, "-m", "continuum_nav.cli", "ros"]
    nav = subprocess.Popen(cmd + ["navigator", scenario, "--executor", nav_ex], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        dur = [] if duration is None else ["--duration", str(duration)]
        subprocess.run(cmd + ["sim", scenario, "--rate", str(rate), *dur, "--executor", sim_ex, "--metrics-out", str(out),
                              "--quiet", "--wait", "30"], env=env, check=True, timeout=3600)
    finally:
        nav.send_signal(signal.SIGINT)
        nav.communicate(timeout=30)
    return json.loads(out.read_text())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="paper-fig11-8", help="built-in scenario or .toml file")
    p.add_argument("--rate", type=float, default=1.0, help="multiple of real time (0: lockstep)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    p.add_argument("--setups", default="single,events,thread", help="comma-separated: " + ", ".join(SETUPS))
    p.add_argument("--repeat", type=int, default=1, help="runs per setup (interleaved)")
    p.add_argument("--load", type=int, default=0, help="busy-loop processes running beside the pair")
    p.add_argument("--out", type=Path, default=None, help="write every run's metrics here (JSON)")
    a = p.parse_args(argv)
    setups = [s for s in a.setups.split(",") if s]
    bad = [s for s in setups if s not in SETUPS]
    if bad:
        p.error(f"--setups: unknown {bad}, expected some of {list(SETUPS)}")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID") or str(random.randint(100, 199)))
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f} before, Python {platform.python_version()}, ROS_DOMAIN_ID "
          f"{env['ROS_DOMAIN_ID']}, scenario {a.scenario}, rate {a.rate:g}, {a.load} busy processes beside")
    print(f"{'setup':7} {'ticks':>6} {'answered':>8} {'missed':>6} {'ticks/s':>7} {'median ms':>9} {'p99 ms':>7} "
          f"{'max ms':>7} {'tip err mm':>10} reached")
    rows = []
    hogs: list[mp.Process] = []
    if a.load:
        stop_at = time.time() + 24 * 3600
        hogs = [mp.Process(target=_busy, args=(stop_at,), daemon=True) for _ in range(a.load)]
        for h in hogs:
            h.start()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(a.repeat):
                for setup in setups:
                    m = _run(env, a.scenario, a.rate, a.duration, setup, Path(tmp) / f"{setup}{r}.json")
                    lat = m["latency_ms"]
                    print(f"{setup:7} {m['ticks']:6d} {m['answered']:8d} {m['missed_commands']:6d} {m['tick_rate_hz']:7.0f} "
                          f"{lat['median']:9.3f} {lat['p99']:7.3f} {lat['max']:7.3f} {m['final_tip_error'] * 1e3:10.2f} "
                          f"{m['reached']}", flush=True)
                    rows.append({"setup": setup, "load": a.load, **m})
    finally:
        for h in hogs:
            h.terminate()
    if a.out:
        a.out.write_text(json.dumps(rows, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
