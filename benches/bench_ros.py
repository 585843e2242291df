"""The ROS 2 nodes over Fast DDS on this machine: the navigator's answer latency (tip_sensors
published -> tendon_rates received, measured by the sim node) and the tick rate the pair
sustains.

    python benches/bench_ros.py                      # lockstep 10 001 ticks + 20 s real time
    python benches/bench_ros.py --scenario sinusoid-crossing --duration 100 --realtime 20

Runs `continuum-nav ros navigator SCENARIO` and `continuum-nav ros sim SCENARIO` as two
processes (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a domain of its own): first in lockstep
(`--rate 0`: each tick waits for its answer, as fast as the pair runs), then at real time
(`--rate 1`: 1/dt ticks per second; an answer later than the next tick is a missed command).
Prints one row per run and writes the metrics JSON of both to --out.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
from pathlib import Path


def _run(env: dict[str, str], scenario: str, rate: float, duration: float, out: Path) -> dict:
    cmd = [sys.executable, "-m", "continuum_nav.cli", "ros"]
    nav = subprocess.Popen(cmd + ["navigator", scenario], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        subprocess.run(cmd + ["sim", scenario, "--rate", str(rate), "--duration", str(duration), "--metrics-out", str(out),
                              "--quiet"], env=env, check=True, timeout=3600)
    finally:
        nav.send_signal(signal.SIGINT)
        nav.communicate(timeout=20)
    return json.loads(out.read_text())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="sinusoid-crossing", help="built-in scenario or .toml file")
    p.add_argument("--duration", type=float, default=100.0, help="simulated seconds of the lockstep run (100 s = 10 001 ticks at dt 0.01)")
    p.add_argument("--realtime", type=float, default=20.0, help="seconds of the real-time run (0: skip)")
    p.add_argument("--out", type=Path, default=None, help="write both runs' metrics here (JSON)")
    a = p.parse_args(argv)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID") or str(random.randint(100, 199)))
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, scenario {a.scenario}")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        runs = [("lockstep", 0.0, a.duration)] + ([("real time", 1.0, a.realtime)] if a.realtime > 0 else [])
        print(f"{'mode':10} {'ticks':>7} {'answered':>9} {'missed':>7} {'ticks/s':>8} {'median ms':>10} {'p99 ms':>8} "
              f"{'max ms':>8} reached collided")
        for label, rate, dur in runs:
            m = _run(env, a.scenario, rate, dur, Path(tmp) / f"{rate}.json")
            lat = m["latency_ms"]
            print(f"{label:10} {m['ticks']:7d} {m['answered']:9d} {m['missed_commands']:7d} {m['tick_rate_hz']:8.0f} "
                  f"{lat['median']:10.3f} {lat['p99']:8.3f} {lat['max']:8.3f} {m['reached']!s:7} {m['collided']}")
            rows[label] = m
    if a.out:
        a.out.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
