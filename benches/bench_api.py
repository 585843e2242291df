"""Timing of the bound Python API against the same work in Rust (see the criterion benches).

Run: python benches/bench_api.py
"""

from __future__ import annotations

import platform
import timeit

import numpy as np

import continuum_nav as cn


def best(stmt, number: int, repeat: int = 7) -> float:
    """Best time per call [us] over `repeat` rounds of `number` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number * 1e6


def main() -> None:
    robot = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
    q = np.array([0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003])
    sig = np.linspace(0.0, 3.0, 16)
    ekf = cn.MultistageEKF(robot, all_segments=True, x0=q)
    y = robot.tips(q)
    u = np.full(9, 1e-4)
    nav = {m: cn.Navigator(robot, method=m, goal=(0.05, 0.0, 0.25)) for m in ("guarded", "electric", "magnetic")}
    three = cn.Spheres([[0.035, 0.0, 0.15, 0.02], [-0.03, 0.02, 0.22, 0.015], [0.0, -0.035, 0.08, 0.015]])
    ball = cn.Spheres([[0.04, 0.0, 0.15, 0.02]])
    sc = cn.Scenario.from_toml("duration = 10.0\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n[[obstacles]]\ncenter = [0.05, 0.0, 0.15]\nradius = 0.02\n")
    rows = [
        ("pose_jacobian, 16 points (one call)", best(lambda: robot.pose_jacobian(q, sig), 20000)),
        ("jacobian, 16 points (one call)", best(lambda: robot.jacobian(q, sig), 20000)),
        ("position, 1 point", best(lambda: robot.position(q, 1.5), 50000)),
        ("MultistageEKF.step, 3 segments", best(lambda: ekf.step(u, y), 20000)),
        ("Navigator.command electric, 1 sphere", best(lambda: nav["electric"].command(q, ball), 20000)),
        ("Navigator.command magnetic, 1 sphere", best(lambda: nav["magnetic"].command(q, ball), 20000)),
        ("Navigator.command guarded, 1 sphere", best(lambda: nav["guarded"].command(q, ball), 5000)),
        ("Navigator.command guarded, 3 spheres (QP active)", best(lambda: nav["guarded"].command(q, three), 5000)),
    ]
    res = {m: cn.simulate(sc, method=m) for m in ("guarded", "electric", "magnetic")}
    wall = {m: best(lambda m=m: cn.simulate(sc, method=m), 3, 3) / res[m].n_ticks for m in res}
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"{'call':44s} {'us':>8s}")
    for name, us in rows:
        print(f"{name:44s} {us:8.2f}")
    for m in res:
        print(f"{'simulate ' + m + ', wall per tick (all work)':44s} {wall[m]:8.2f}")
        print(f"{'simulate ' + m + ', estimator+navigator':44s} {res[m].metrics['us_per_tick']:8.2f}")


if __name__ == "__main__":
    main()
