"""What raises the estimator's ``actuator`` flag on the quasi-static rod (issue 24): steps each
case through a :class:`continuum_nav.Session` on ``cosserat-static`` (as shipped,
:func:`continuum_nav.bench.rod.as_shipped`) and, for every tendon column the health monitor
names stuck (latched: the estimator predicts it still, the navigator holds it), prints the tick,
how slack that tendon was (its commanded deviation, integrated from ``initial.q`` and clamped as
the plant's tendon controllers do, minus the deviation the rod measures: positive is a tendon
longer than its path) and, over the ``identify_window`` ticks before, the commanded motion
against the measured one and the ticks on which it was slack.

    python benches/rod_actuator.py                       # paper-fig11-11
    python benches/rod_actuator.py --families static-clutter moving --n 10 --seed 11
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

#: A tendon is counted slack when its commanded deviation exceeds the measured one by this [m].
SLACK = 1e-4


def trace(case: dict[str, Any], plant: str = "cosserat-static") -> dict[str, Any]:
    import continuum_nav as cn
    from continuum_nav._core import Session

    d = {**case, "plant": {**case.get("plant", {}), "model": plant}}
    sc = cn.Scenario.from_dict(d)
    lim = np.asarray(sc.robot().tendon_limits)
    window = int(((d.get("estimator") or {}).get("health") or {}).get("identify_window", 50))
    s = Session(sc, seed=int(d.get("seed", 0)), record=False)
    q_cmd = np.clip(np.asarray(sc.to_dict()["initial"]["q"], dtype=float), lim[:, 0], lim[:, 1])
    cmd, meas, flags, stuck = [], [], [], []
    hold_not_ready = 0
    while not s.done:
        # The state's q_true is the rod's after the tick's motion, as q_cmd is after this update.
        s.step()
        st = s.state()
        u = np.asarray(st["command"], dtype=float)
        q_cmd = np.clip(q_cmd + s.dt * u, lim[:, 0], lim[:, 1])
        cmd.append(q_cmd.copy())
        meas.append(np.asarray(st["q_true"], dtype=float))
        flags.append(bool(st["actuator"]))
        stuck.append(np.asarray(st["stuck_tendons"], dtype=bool))
        hold_not_ready += (st["info"] or {}).get("mode") == "hold" and not st["ready"]
    c, m, sk = np.asarray(cmd), np.asarray(meas), np.asarray(stuck)
    named = []
    for j in range(c.shape[1]):
        on = np.flatnonzero(sk[:, j])
        if on.size == 0:
            continue
        k = int(on[0])
        a = max(k - window, 0)
        slack = c[a : k + 1, j] - m[a : k + 1, j]
        named.append({"tendon": j, "tick": k, "slack": float(slack[-1]), "slack_start": float(slack[0]),
                      "commanded": float(c[k, j] - c[a, j]), "measured": float(m[k, j] - m[a, j]),
                      "slack_ticks": int((slack > SLACK).sum()), "window_ticks": int(slack.size)})
    mt = s.metrics()
    return {"ticks": len(flags), "actuator_ticks": int(sum(flags)), "named": named, "held": bool(mt["held"]),
            "goals": f"{int(mt['goals_reached'])}/{int(mt['position_goals'])}", "hold_ticks": int(mt["hold_ticks"]), "reinits": int(mt["reinits"]), "hold_not_ready": int(hold_not_ready),
            "final_tip_error": float(mt["final_tip_error"])}


def main(argv: list[str] | None = None) -> int:
    import continuum_nav as cn
    from continuum_nav.bench.rod import as_shipped

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="scenarios/paper-fig11-11.toml")
    ap.add_argument("--families", nargs="+", default=None)
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--plant", default="cosserat-static")
    a = ap.parse_args(argv)
    if a.families:
        from continuum_nav.bench.registry import generate

        cases = [as_shipped(c) for fam in a.families for c in generate(fam, a.n, a.seed)]
    else:
        d = cn.Scenario.from_file(a.scenario).to_dict()
        d.pop("plant", None)
        cases = [as_shipped(d)]
    mm = 1e3
    runs = flagged = ticks = flagged_held = n_named = n_slack = 0
    for case in cases:
        r = trace(case, a.plant)
        runs += 1
        ticks += r["actuator_ticks"]
        if r["actuator_ticks"]:
            flagged += 1
            flagged_held += r["held"]
        print(f"{case.get('name', '?')}: goals {r['goals']}, held {r['held']}, actuator flag on {r['actuator_ticks']}/{r['ticks']} ticks, "
              f"safe-mode hold {r['hold_ticks']} ticks ({r['hold_not_ready']} not ready), lockout re-initialisations {r['reinits']}, final tip error {mm * r['final_tip_error']:.1f} mm")
        for e in r["named"]:
            n_named += 1
            n_slack += e["slack_ticks"] > e["window_ticks"] // 2
            print(f"  tendon {e['tendon']} named stuck at tick {e['tick']}: slack {mm * e['slack_start']:.2f} -> {mm * e['slack']:.2f} mm over the "
                  f"{e['window_ticks']} ticks before (slack on {e['slack_ticks']}), commanded {mm * e['commanded']:+.2f} mm, measured {mm * e['measured']:+.2f} mm")
    print(f"runs with the actuator flag {flagged}/{runs} (held {flagged_held}/{flagged}), flag ticks {ticks}; "
          f"columns named stuck {n_named}, slack on most of the window before {n_slack}/{n_named}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
