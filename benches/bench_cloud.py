"""Per-tick cost of point-cloud obstacles against cloud size, through the Python API.

The cloud: 10^3 .. 10^6 points on the surfaces of three spheres around the body (the fixture of
the criterion benches, crates/continuum-nav-core/benches/cloud.rs), all within the barrier
distance, so every tick guards several clearance minima with safety rows. Per size:

- build: ``cn.PointCloud(points)`` (copy into Rust and k-d tree build: once per sensor frame);
- tick: one ``Navigator.command(q, cloud)`` call of the default (guarded) navigator, safety rows
  and QP included, over a closed loop of ``TICKS`` ticks (``q += dt u``) toward a goal among the
  spheres: median, p99 and max over the ticks.

Run: python benches/bench_cloud.py [--write]   (--write puts the table into docs/point-clouds.md
between ``<!-- cloud-table -->`` and ``<!-- /cloud-table -->``)
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import continuum_nav as cn
import numpy as np
from continuum_nav.bench.blocks import page_paths, write_block

ROOT = Path(__file__).resolve().parents[1]
SIZES = (1_000, 10_000, 100_000, 1_000_000)
SPHERES = ((0.035, 0.0, 0.15, 0.02), (-0.03, 0.02, 0.22, 0.015), (0.0, -0.035, 0.08, 0.015))
Q0 = np.array([0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003])
GOAL = (0.05, 0.0, 0.25)
TICKS = 300
DT = 0.01
BEGIN, END = "<!-- cloud-table -->", "<!-- /cloud-table -->"


def cloud_points(m: int) -> np.ndarray:
    """(m, 3) points [m]: Fibonacci lattices on the three spheres (m // 3 each)."""
    per = m // len(SPHERES)
    k = np.arange(per) + 0.5
    z = 1.0 - 2.0 * k / per
    s = np.sqrt(1.0 - z * z)
    a = np.pi * (3.0 - np.sqrt(5.0)) * (k - 0.5)
    unit = np.stack([s * np.cos(a), s * np.sin(a), z], axis=1)
    return np.concatenate([np.asarray(c[:3]) + unit * c[3] for c in SPHERES])


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, load average {load:.1f} at the start"


def measure(m: int, robot: cn.Robot, voxel: float | None = None) -> dict:
    pts = cloud_points(m)
    builds = []
    for _ in range(3 if m >= 1_000_000 else 7):
        t0 = time.perf_counter()
        cloud = cn.PointCloud(pts, voxel_size=voxel)
        builds.append(time.perf_counter() - t0)
    nav = cn.Navigator(robot, goal=GOAL, dt=DT)
    q = Q0.copy()
    ticks, rows = [], []
    for _ in range(TICKS):
        t0 = time.perf_counter()
        u, info = nav.command_info(q, cloud)
        ticks.append(time.perf_counter() - t0)
        rows.append(info["barriers"])
        q = q + DT * u
    us = np.asarray(ticks) * 1e6
    return {
        "points": len(pts),
        "kept": len(cloud),
        "voxel": voxel,
        "build_ms": float(np.median(builds) * 1e3),
        "tick_median_us": float(np.median(us)),
        "tick_p99_us": float(np.percentile(us, 99)),
        "tick_max_us": float(us.max()),
        "rows_mean": float(np.mean(rows)),
        "over_1ms": int((us > 1000.0).sum()),
    }


def table(results: list[dict]) -> str:
    lines = [
        f"Machine: {machine()}. Script: `python benches/bench_cloud.py --write`; {TICKS} closed-loop ticks of the default navigator per size.",
        "",
        "| cloud points | kept (voxel) | index build [ms] | tick median [us] | tick p99 [us] | tick max [us] | ticks over 1 ms | safety rows per tick (mean) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        kept = f"{r['kept']} ({r['voxel'] * 1e3:g} mm)" if r["voxel"] else f"{r['kept']}"
        lines.append(
            f"| {r['points']:,} | {kept} | {r['build_ms']:.2f} | {r['tick_median_us']:.0f} | {r['tick_p99_us']:.0f} | {r['tick_max_us']:.0f} | {r['over_1ms']}/{TICKS} | {r['rows_mean']:.1f} |"
        )
    return "\n".join(lines)


def write(block: str) -> None:
    """The table into the block of docs/point-clouds.md."""
    for path in page_paths("cloud-table", ROOT):
        write_block(path, block + "\n", BEGIN, END)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write the table into docs/point-clouds.md")
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    args = ap.parse_args()
    robot = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
    results = [measure(m, robot) for m in args.sizes]
    # The largest frame down-sampled on a 1 mm grid (clearance error <= 0.87 mm, in the margin).
    results.append(measure(max(args.sizes), robot, voxel=1e-3))
    block = table(results)
    print(block)
    if args.write:
        write(block)


if __name__ == "__main__":
    main()
