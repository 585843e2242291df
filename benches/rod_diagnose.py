"""Why the default loop misses goals and collides on the quasi-static rod (issue 24): steps each
case through a :class:`continuum_nav.Session` on ``cosserat-static`` (as shipped,
:func:`continuum_nav.bench.rod.as_shipped`) and classifies every miss and collision from the
per-tick state. Prints one line per case and the counts; ``--json FILE`` keeps the rows.

    python benches/rod_diagnose.py --families narrow-passage trap moving --n 30 --seed 11

Per miss (a goal not reached, or the last not held) the flags at the end of the run:

- ``limit``: a tendon's commanded deviation (the rates integrated from ``initial.q`` and
  clamped, as the plant's tendon controllers do) within 0.3 mm of its limit;
- ``filter``: the safety filter changed the command on more than half of the last second's
  ticks (with the estimated and the true clearance at the end);
- ``estimate``: the estimated tip is within the goal tolerance and the true tip is not (the
  estimator's error, or the model's: the constant-curvature body of the estimate is not the rod);
- ``escape``: the escape planner steered on more than half of the last second's ticks;
- ``safe``: the loop was in safe mode (hold or retreat) on more than half of the last second;
- ``slow``: none of these, the estimated tip still closing in (the run ended first).

Per collision: the tick, the estimated body's clearance there against the true one and the
margin, and the obstacle's closing speed on the body.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

LIMIT_BAND = 3e-4


def diagnose(case: dict[str, Any], plant: str = "cosserat-static", overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    import continuum_nav as cn
    from continuum_nav._core import Session
    from continuum_nav.bench.families import clearance

    d = {**case, "plant": {**case.get("plant", {}), "model": plant}}
    if overrides:
        for k, v in overrides.items():
            d[k] = {**d.get(k, {}), **v}
    sc = cn.Scenario.from_dict(d)
    robot = sc.robot()
    sigmas = np.asarray(robot.backbone_sigmas(20))
    lim = np.asarray(robot.tendon_limits)
    s = Session(sc, seed=int(d.get("seed", 0)), record=False)
    dt = s.dt
    # The plant's tendon controllers integrate from the initial command (clamped), not from the
    # deviations the rod measures: on the rod a tendon commanded longer than the bend makes it
    # starts slack (paper-fig11-11: 3 mm commanded, 0.92 mm measured).
    q_cmd = np.clip(np.asarray(sc.to_dict()["initial"]["q"], dtype=float), lim[:, 0], lim[:, 1])
    ticks: list[dict[str, Any]] = []
    err = None
    while not s.done:
        try:
            s.step()
        except Exception as e:  # noqa: BLE001 - a plant error ends the run; it is a result
            err = f"{type(e).__name__}: {e}"
            break
        st = s.state()
        info = st["info"] or {}
        u = np.asarray(st["command"], dtype=float)
        q_cmd = np.clip(q_cmd + dt * u, lim[:, 0], lim[:, 1])
        spheres = np.asarray(st["spheres"], dtype=float).reshape(-1, 4)
        q_est = np.asarray(st["q_est"], dtype=float)
        tip_est = np.asarray(robot.tips(q_est))[-1]
        tip_true = np.asarray(st["tips_true"])[-1]
        ticks.append({
            "t": st["t"], "clear": st["clearance"], "clear_est": clearance(robot, q_est, spheres) if len(spheres) else float("inf"),
            "tip_err": st["tip_error"], "tip_est_err": float(np.linalg.norm(tip_est - st["goal"])),
            "tip_gap": float(np.linalg.norm(tip_est - tip_true)),
            "seg_gap": float(np.max(np.linalg.norm(np.asarray(robot.tips(q_est)) - np.asarray(st["tips_true"]), axis=1))),
            "filtered": bool(info.get("filtered", False)), "infeasible": bool(info.get("infeasible", False)),
            "escaping": bool(info.get("escaping", False)), "mode": info.get("mode", "navigate"),
            "margin": float(info.get("margin", float("nan"))), "spheres": spheres, "q_cmd": q_cmd.copy(), "q_est": q_est,
            "healthy": bool(st["healthy"]), "ready": bool(st["ready"]),
        })
    m = dict(s.metrics())
    tol = sc.goal_tolerance
    row: dict[str, Any] = {
        "case": case["name"], "error": err, "reached": bool(m["reached"]), "held": bool(m["held"]),
        "collided": bool(m["collided"]), "success": bool(m["success"]), "ticks": len(ticks),
        "filtered_ticks": int(m["filtered_ticks"]), "infeasible_ticks": int(m["infeasible_ticks"]),
        "body_error_p99": m.get("body_error_p99"), "body_error_max": m.get("body_error_max"),
        "shape_error_max": m.get("shape_error_max"), "tolerance": tol,
        "actuator_flags": int(m.get("health_actuator", 0)), "retreat_ticks": int(m.get("retreat_ticks", 0)),
        "hold_ticks": int(m.get("hold_ticks", 0)),
    }
    if not ticks:
        return row
    last = ticks[-1]
    k1 = max(1, int(round(1.0 / dt)))
    tail = ticks[-k1:]
    frac = lambda key: sum(bool(x[key]) for x in tail) / len(tail)  # noqa: E731
    limit_gap = np.minimum(last["q_cmd"] - lim[:, 0], lim[:, 1] - last["q_cmd"])
    est_gap = np.minimum(last["q_est"] - lim[:, 0], lim[:, 1] - last["q_est"])
    row.update({
        "final_tip_err": last["tip_err"], "final_tip_est_err": last["tip_est_err"], "final_tip_gap": last["tip_gap"],
        "final_seg_gap": last["seg_gap"], "final_clear": last["clear"], "final_clear_est": last["clear_est"],
        "final_margin": last["margin"], "limit_gap_min": float(limit_gap.min()), "est_limit_gap_min": float(est_gap.min()),
        "tail_filtered": frac("filtered"), "tail_infeasible": frac("infeasible"), "tail_escaping": frac("escaping"),
        "tail_safe": sum(x["mode"] != "navigate" for x in tail) / len(tail),
        "escaping_ticks": sum(x["escaping"] for x in ticks),
        "tip_est_err_1s_ago": tail[0]["tip_est_err"],
    })
    if not row["success"] and not row["collided"] or (row["collided"] and not row["reached"]):
        flags = []
        if limit_gap.min() < LIMIT_BAND:
            flags.append("limit")
        if row["tail_filtered"] > 0.5:
            flags.append("filter")
        if last["tip_est_err"] < tol <= last["tip_err"]:
            flags.append("estimate")
        if row["tail_escaping"] > 0.5:
            flags.append("escape")
        if row["tail_safe"] > 0.5:
            flags.append("safe")
        if not flags:
            flags.append("slow" if tail[0]["tip_est_err"] - last["tip_est_err"] > 1e-3 else "other")
        row["flags"] = flags
    hit = next((i for i, x in enumerate(ticks) if x["clear"] < 0), None)
    if hit is not None:
        x = ticks[hit]
        prev = ticks[max(0, hit - 10)]
        # The obstacle's closing speed: how fast the sphere centres move toward the estimated
        # body's closest point, over the last 10 ticks.
        sp, sp0 = x["spheres"], prev["spheres"]
        vel = (sp[:, :3] - sp0[:, :3]) / max(dt, (x["t"] - prev["t"]))
        pts = np.asarray(robot.position(x["q_est"], sigmas))
        dist = np.linalg.norm(pts[:, None, :] - sp[None, :, :3], axis=2) - sp[None, :, 3]
        i_pt, k = np.unravel_index(np.argmin(dist), dist.shape)
        dirn = pts[i_pt] - sp[k, :3]
        dirn /= max(np.linalg.norm(dirn), 1e-12)
        first_below = next((i for i, y in enumerate(ticks) if y["clear_est"] < y["margin"]), None)
        row.update({
            "hit_t": x["t"], "hit_clear": min(y["clear"] for y in ticks), "hit_clear_est": x["clear_est"], "hit_margin": x["margin"],
            "hit_gap": x["clear_est"] - x["clear"], "hit_seg_gap": x["seg_gap"], "hit_closing": float(vel[k] @ dirn),
            "hit_clear_rate": (x["clear"] - prev["clear"]) / max(dt, x["t"] - prev["t"]),
            "hit_mode": x["mode"], "hit_filtered": x["filtered"], "hit_infeasible": x["infeasible"], "hit_escaping": x["escaping"],
            "hit_healthy": x["healthy"], "est_below_margin_t": None if first_below is None else ticks[first_below]["t"],
            "min_clear_est": min(y["clear_est"] for y in ticks),
        })
    return row


def _mm(v: Any) -> str:
    return "-" if v is None else f"{1000 * v:.2f}"


def main(argv: list[str] | None = None) -> int:
    from continuum_nav.bench.registry import generate
    from continuum_nav.bench.rod import as_shipped

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", nargs="+", default=["narrow-passage", "trap", "moving"])
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--plant", default="cosserat-static")
    ap.add_argument("--json", default=None)
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=JSON", help="override a key, e.g. navigator.barrier_margin=0.006")
    a = ap.parse_args(argv)
    over: dict[str, Any] = {}
    for kv in a.set:
        key, val = kv.split("=", 1)
        table, k = key.split(".", 1)
        over.setdefault(table, {})[k] = json.loads(val)
    rows = []
    for fam in a.families:
        for case in generate(fam, a.n, a.seed):
            r = diagnose(as_shipped(case), a.plant, over)
            r["family"] = fam
            rows.append(r)
            print(
                f"{r['case']}: reached={r['reached']} held={r['held']} coll={r['collided']} flags={r.get('flags', '')} "
                f"tip={_mm(r.get('final_tip_err'))} est={_mm(r.get('final_tip_est_err'))} gap={_mm(r.get('final_tip_gap'))} "
                f"lim={_mm(r.get('limit_gap_min'))} filt={r.get('tail_filtered', 0):.2f} esc={r.get('tail_escaping', 0):.2f} "
                f"safe={r.get('tail_safe', 0):.2f} clr={_mm(r.get('final_clear'))}/{_mm(r.get('final_clear_est'))} "
                + (f"HIT t={r['hit_t']:.2f} clr={_mm(r['hit_clear'])} est={_mm(r['hit_clear_est'])} marg={_mm(r['hit_margin'])} "
                   f"close={_mm(r['hit_closing'])}mm/s mode={r['hit_mode']} esc={r['hit_escaping']}" if "hit_t" in r else ""),
                flush=True,
            )
    n = len(rows)
    print(f"collisions {sum(r['collided'] for r in rows)}/{n}, reached {sum(r['reached'] for r in rows)}/{n}, "
          f"reached and held {sum(r['success'] for r in rows)}/{n}, errors {sum(r['error'] is not None for r in rows)}/{n}")
    misses = [r for r in rows if "flags" in r]
    counts: dict[str, int] = {}
    for r in misses:
        for f in r["flags"]:
            counts[f] = counts.get(f, 0) + 1
    print(f"misses {len(misses)}: " + ", ".join(f"{k} {v}/{len(misses)}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1])))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
