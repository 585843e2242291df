"""Can the quasi-static rod (``cosserat-static``) reach a scenario's goals at all, and what does
it do right after the first navigation command (issue 24, ``paper-fig11-11``)?

``reach``: for every position goal, a bounded least-squares search over the commanded tendon
deviations (3N, within the tendon limits; the plant's tension law enforces the tension limit) of
the rod's equilibrium tip, from several starts (the initial command, the constant-curvature
inverse kinematics of the goal, random commands), with no obstacle and with the rod's clearance
to the scenario's (static) spheres kept at least 0 and 4 mm (a penalty). Prints per goal and
floor the closest distance, the peak tension and the largest |deviation| of the best command,
its clearance, the lowest peak tension among the starts that end within 0.1 mm, and whether a
cold start (the plant built at the command, ramped from the straight rod) lands on the same
equilibrium.

``trace``: the run as shipped (:func:`continuum_nav.bench.rod.as_shipped`) stepped through a
``Session``; the commanded deviations replayed through the same plant give the tensions. Prints
the ticks around the first navigation command (tip, estimated tip, tensions), then sweeps the
rod's equilibrium along the commands of the jump forward, backward and by cold starts (a branch
switch or snap-through shows as a step or as forward and backward disagreeing), the tip's
response to shortening each tendon by 0.1 mm on the rod against the estimator's
constant-curvature Jacobian, and the same run started taut (``initial.q`` set to the deviations
the rod measures at the start, so that no tendon starts slack).

    python benches/rod_reach.py [--case scenarios/paper-fig11-11.toml] [--starts 6] [--part reach trace]

The plant runs as crates/continuum-nav-sim/examples/rod_serve.rs (built by cargo).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

import continuum_nav as cn

ROOT = Path(__file__).resolve().parents[1]
#: Clearance floors of the search [m]: none, touching, the navigator's default barrier margin.
FLOORS: tuple[float | None, ...] = (None, 0.0, 0.004)
#: A command within this distance of its goal counts as reaching it exactly [m].
EXACT = 1e-4


class Rod:
    """The Rust plant behind a pipe (examples/rod_serve.rs): each call one warm-started tick."""

    def __init__(self, robot: cn.Robot, plant: dict[str, Any], q0: Any) -> None:
        cmd = ["cargo", "run", "--release", "-q", "-p", "continuum-nav-sim", "--example", "rod_serve"]
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1, env=os.environ)
        init = {"robot": {"segment": robot.segments},
                "plant": {**{k: v for k, v in plant.items() if k != "damping"}, "model": "cosserat-static"},
                "q0": [float(v) for v in q0]}
        self.warm_failures = 0
        self.calls = 0
        self.last = self._send(init)

    def _send(self, msg: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(msg) + "\n")
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("rod_serve ended (see its stderr)")
        r = json.loads(line)
        for k in ("q_cmd", "q", "tips", "points", "tensions"):
            r[k] = np.asarray(r[k], dtype=float)
        return r

    def __call__(self, q: Any, cold: bool = False) -> dict[str, Any]:
        """The equilibrium at the command q (3N) [m]: a warm tick from the last one, or (cold, or
        when the warm tick fails, as a jump far from the last command can) a plant built at q."""
        self.calls += 1
        msg = {"q": [float(v) for v in q], "cold": cold}
        self.last = self._send(msg)
        if not self.last["ok"] and not cold:
            self.warm_failures += 1
            self.last = self._send({**msg, "cold": True})
        if not self.last["ok"]:
            raise RuntimeError(f"rod_serve: {self.last['error']}")
        return self.last

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def clearance(points: np.ndarray, spheres: np.ndarray, body_radius: float) -> float:
    """Least clearance [m] of the sampled centreline (50 points per segment), grown by the body
    radius, to the spheres (K, 4); +inf without spheres."""
    if len(spheres) == 0:
        return float("inf")
    d = np.linalg.norm(points[:, None, :] - spheres[None, :, :3], axis=2) - spheres[None, :, 3]
    return float(d.min()) - body_radius


def search(rod: Rod, goal: np.ndarray, lim: np.ndarray, starts: dict[str, np.ndarray], spheres: np.ndarray,
           body_radius: float, floor: float | None) -> list[dict[str, Any]]:
    """One bounded least-squares search per start; the rows sorted by distance."""
    rows = []
    for name, q0 in starts.items():
        rod(q0, cold=True)

        def resid(q: np.ndarray) -> np.ndarray:
            out = rod(q)
            pen = 0.0 if floor is None else 10.0 * max(0.0, floor - clearance(out["points"], spheres, body_radius))
            return np.r_[out["tips"][-1] - goal, pen]

        res = least_squares(resid, q0, bounds=(lim[:, 0], lim[:, 1]), diff_step=1e-3, x_scale=1e-3, max_nfev=400)
        out = rod(res.x)
        cold = rod(res.x, cold=True)
        rows.append({"start": name, "q": res.x, "dist": float(np.linalg.norm(out["tips"][-1] - goal)),
                     "tension": float(out["tensions"].max()), "dev": float(np.abs(res.x).max()), "tensions": out["tensions"],
                     "dev_taut": float(np.abs(res.x[out["tensions"] > 0]).max(initial=0.0)),
                     "clear": clearance(out["points"], spheres, body_radius),
                     "cold_gap": float(np.linalg.norm(cold["tips"][-1] - out["tips"][-1])),
                     "tip_r": float(np.linalg.norm(out["tips"][-1])), "arc": float(np.linalg.norm(np.diff(out["points"], axis=0), axis=1).sum())})
    return sorted(rows, key=lambda r: r["dist"])


def reach(sc: cn.Scenario, n_starts: int) -> None:
    d = sc.to_dict()
    robot = sc.robot()
    lim = np.asarray(robot.tendon_limits)
    spheres = np.asarray([[*o["center"], o["radius"]] for o in d.get("obstacles", []) if not o.get("waypoints")], dtype=float).reshape(-1, 4)
    body_radius = float(robot.segments[0]["radius"])
    rod = Rod(robot, d["plant"], d["initial"]["q"])
    q_init = np.asarray(d["initial"]["q"], dtype=float)
    print(f"limits: deviations [{1e3 * lim[:, 0].min():.1f}, {1e3 * lim[:, 1].max():.1f}] mm, tension <= {d['plant']['max_tension']:.0f} N; "
          f"spheres {spheres.tolist()}, body radius {1e3 * body_radius:.1f} mm")
    for gi, g in enumerate(d["goals"]):
        if "position" not in g:
            continue
        goal = np.asarray(g["position"], dtype=float)
        cc = least_squares(lambda q: np.asarray(robot.tips(q))[-1] - goal, q_init, bounds=(lim[:, 0], lim[:, 1])).x
        rng = np.random.default_rng(1000 + gi)
        starts = {"initial": q_init, "cc-ik": cc} | {f"random-{k}": rng.uniform(0.7 * lim[:, 0], 0.7 * lim[:, 1]) for k in range(max(0, n_starts - 2))}
        for floor in FLOORS:
            t0 = time.perf_counter()
            rows = search(rod, goal, lim, starts, spheres, body_radius, floor)
            best = rows[0]
            exact = [r for r in rows if r["dist"] < EXACT]
            low = min(exact, key=lambda r: r["tension"]) if exact else None
            fl = "none" if floor is None else f"{1e3 * floor:.0f} mm"
            print(f"goal {gi} {np.round(1e3 * goal, 1).tolist()} mm, clearance floor {fl}: closest {1e3 * best['dist']:.2f} mm "
                  f"(start {best['start']}), peak tension {best['tension']:.1f} N, largest |deviation| {1e3 * best['dev']:.2f} mm, "
                  f"clearance {1e3 * best['clear']:.1f} mm, cold start {1e3 * best['cold_gap']:.1e} mm off; "
                  f"within {1e3 * EXACT:.1f} mm from {len(exact)}/{len(rows)} starts"
                  + ("" if exact else f"; its tip {1e3 * best['tip_r']:.2f} mm from the base against the goal's {1e3 * float(np.linalg.norm(goal)):.2f}, "
                     f"centreline {1e3 * best['arc']:.2f} mm of {1e3 * sum(s['length'] for s in robot.segments):.0f}")
                  + (f", lowest peak tension {low['tension']:.1f} N (|deviation| <= {1e3 * low['dev']:.2f} mm, on the taut tendons <= {1e3 * low['dev_taut']:.2f} mm; "
                     f"q = {np.round(1e3 * low['q'], 2).tolist()} mm, tensions {np.round(low['tensions'], 1).tolist()} N)" if low else "")
                  + f" [{time.perf_counter() - t0:.0f} s]", flush=True)
    print(f"warm ticks that failed and were solved cold: {rod.warm_failures}/{rod.calls}")
    rod.close()


def trace(sc: cn.Scenario, ticks_after: int) -> None:
    from continuum_nav._core import Session

    from continuum_nav.bench.rod import as_shipped, rod_row

    d = as_shipped(sc.to_dict())
    d["plant"] = {**d.get("plant", {}), "model": "cosserat-static"}
    robot = sc.robot()
    lim = np.asarray(robot.tendon_limits)
    s = Session(cn.Scenario.from_dict(d), seed=int(d.get("seed", 0)), record=False)
    rod = Rod(robot, d["plant"], d["initial"]["q"])
    q_cmd = np.asarray(d["initial"]["q"], dtype=float)
    first = None
    rows = []
    # The state's tips_true are the readings' tick (before this tick's motion); the replayed
    # plant's tip is after it, so a row's rod tip is the next row's true tip.
    while not s.done and (first is None or len(rows) < first + ticks_after):
        s.step()
        st = s.state()
        u = np.asarray(st["command"], dtype=float)
        q_cmd = np.clip(q_cmd + s.dt * u, lim[:, 0], lim[:, 1])
        out = rod(q_cmd)
        if first is None and np.abs(u).max() > 0:
            first = len(rows)
        rows.append({"t": st["t"], "mode": (st["info"] or {}).get("mode", "-"), "q_cmd": q_cmd.copy(), "q": out["q"], "tip": out["tips"][-1],
                     "tensions": out["tensions"], "est": np.asarray(robot.tips(np.asarray(st["q_est"])))[-1],
                     "replay_gap": float(np.abs(out["q"] - np.asarray(st["q_true"])).max()), "u": u})
    rod.close()
    if first is None:
        print("no navigation command")
        return
    mm = lambda v: np.round(1e3 * np.asarray(v), 2).tolist()  # noqa: E731
    r0 = rows[0]
    print(f"start: q_cmd {mm(d['initial']['q'])} mm, measured on the rod {mm(r0['q'])} mm, tensions {np.round(r0['tensions'], 2).tolist()} N, "
          f"rod tip {mm(r0['tip'])} mm, constant-curvature tip of q_cmd {mm(np.asarray(robot.tips(d['initial']['q']))[-1])} mm; "
          f"replay of the session's plant within {max(r['replay_gap'] for r in rows):.1e} m")
    print(f"first navigation command at t = {rows[first]['t']:.2f} s")
    for r in rows[max(0, first - 1):]:
        print(f"  t={r['t']:.2f} {r['mode']:8s} |u|max {1e3 * np.abs(r['u']).max():5.1f} mm/s rod tip {mm(r['tip'])} est {mm(r['est'])} "
              f"gap {1e3 * np.linalg.norm(r['tip'] - r['est']):5.1f} mm tensions {np.round(r['tensions'], 2).tolist()} N")
    # The jump: from the command before the first navigation command to the last tick whose tip
    # step is at least a fifth of the first one's.
    steps = [float(np.linalg.norm(rows[k]["tip"] - rows[k - 1]["tip"])) for k in range(first, len(rows))]
    n_fast = next((i for i, v in enumerate(steps) if v < 0.2 * steps[0]), len(steps))
    k_end = first + max(n_fast, 1) - 1
    a, b = rows[first - 1]["q_cmd"], rows[k_end]["q_cmd"]
    print(f"jump: t {rows[first]['t']:.2f}-{rows[k_end]['t']:.2f} s, rod tip moved {1e3 * np.linalg.norm(rows[k_end]['tip'] - rows[first - 1]['tip']):.1f} mm, "
          f"largest step {1e3 * max(steps[: k_end - first + 1]):.2f} mm/tick over {k_end - first + 1} ticks, commands changed by {mm(b - a)} mm")
    j = np.asarray(robot.jacobian(np.asarray(rows[first - 1]["q"]), float(robot.n_segments)))
    print(f"  constant-curvature tip change of that command change at the rod's measured q: {mm(j @ (b - a))} mm")
    rod = Rod(robot, d["plant"], a)
    n = 80
    fw = np.array([rod(a + f * (b - a))["tips"][-1] for f in np.linspace(0, 1, n + 1)])
    bw = np.array([rod(a + f * (b - a))["tips"][-1] for f in np.linspace(1, 0, n + 1)])[::-1]
    cold = np.array([rod(a + f * (b - a), cold=True)["tips"][-1] for f in np.linspace(0, 1, 11)])
    print(f"  sweep in {n} steps: largest tip step {1e3 * np.linalg.norm(np.diff(fw, axis=0), axis=1).max():.3f} mm "
          f"(mean {1e3 * np.linalg.norm(fw[-1] - fw[0]) / n:.3f}), forward against backward {1e3 * np.abs(fw - bw).max():.1e} mm, "
          f"cold starts against forward {1e3 * np.abs(cold - fw[::8]).max():.1e} mm")
    rod(a, cold=True)
    base = rod(a)
    for k in range(len(a)):
        dq = np.zeros_like(a)
        dq[k] = -1e-4
        tip = rod(a + dq)["tips"][-1]
        rod(a)
        print(f"  tendon {k} (tension {base['tensions'][k]:.2f} N) 0.1 mm shorter: rod tip {mm(tip - base['tips'][-1])} mm, "
              f"constant curvature {mm(-1e-4 * j[:, k])} mm")
    rod.close()
    from rod_diagnose import diagnose

    taut = {**d, "initial": {"q": [float(v) for v in r0["q"]]}}
    bare = {**d, "obstacles": []}
    # The health monitor's safe mode off, the first goal alone: what the estimate does when
    # nothing holds the loop.
    free = {**bare, "goals": d["goals"][:1], "estimator": {"health": {"enabled": False}}}
    variants = (("as shipped", d), ("started taut", taut), ("without the spheres", bare),
                ("without the spheres, the first goal alone, the health monitor off", free))
    for name, case in variants:
        r = rod_row(case, "cosserat-static")
        g = diagnose(case)
        print(f"{name}: goals {r['goals_reached']}/{r['position_goals']}, collided {r['collided']}, least clearance {1e3 * r['min_clearance']:.2f} mm, "
              f"final tip error {1e3 * r['final_tip_error']:.1f} mm (the estimate's {1e3 * g['final_tip_est_err']:.1f}), peak tension {r['max_tension']:.1f} N, rejected readings {r['rejected_readings']}, "
              f"closest commanded deviation to its limit at the end {1e3 * g['limit_gap_min']:.2f} mm, misses flagged {g.get('flags')}, "
              f"safe mode hold / retreat {g['hold_ticks']} / {g['retreat_ticks']} of {g['ticks']} ticks, actuator flag on {g['actuator_flags']}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default=str(ROOT / "scenarios" / "paper-fig11-11.toml"))
    ap.add_argument("--starts", type=int, default=6, help="starts per goal (the initial command, the CC inverse kinematics, random)")
    ap.add_argument("--after", type=int, default=20, help="ticks traced after the first navigation command")
    ap.add_argument("--part", nargs="+", choices=["reach", "trace"], default=["reach", "trace"])
    a = ap.parse_args(argv)
    sc = cn.Scenario.from_file(a.case)
    if "reach" in a.part:
        reach(sc, a.starts)
    if "trace" in a.part:
        trace(sc, a.after)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
