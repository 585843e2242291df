"""Why the safety margin does not hold on the Cosserat rod: at the tick of the smallest real
clearance, the clearance of the *estimated* body (what the navigator's safety filter guards).

Two runs of ``benches/bench_physics.py``'s set-up: ``paper-fig11-11`` (process noise 1e-8, default
4 mm margin) and benchmark case ``static-clutter-2`` (seed 0; the ``cosserat-qm`` variant's widened margin, read from
docs/physics/summary.json). Prints one line per run.

    python benches/physics_margin_probe.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_physics as b  # noqa: E402

import continuum_nav as cn  # noqa: E402
from continuum_nav import bench  # noqa: E402


def probe(label: str, d: dict, variant: str, margin: float | None) -> str:
    sc = cn.Scenario.from_dict(b._variant(d, variant, margin))
    r = cn.simulate(sc)
    robot = sc.robot()
    k = int(np.argmin(r.clearance))
    sig = np.asarray(robot.backbone_sigmas(20))
    body = np.asarray(robot.position(r.q_est[k], sig))
    radius = robot.radii[np.minimum(np.floor(sig).astype(int), robot.n_segments - 1)]
    est = min(float((np.linalg.norm(body - s[:3], axis=1) - s[3] - radius).min()) for s in r.spheres[k])
    return (f"{label} ({variant}, margin {1e3 * (margin or b.DEFAULT_MARGIN):.1f} mm): smallest real clearance "
            f"{1e3 * r.clearance[k]:.2f} mm at t = {r.t[k]:.2f} s (estimate ready: {bool(r.ready[k])}); estimated body's "
            f"clearance then {1e3 * est:.2f} mm; safety filter active in {r.metrics['filtered_ticks']} ticks")


if __name__ == "__main__":
    print(probe("paper-fig11-11", cn.scenarios.get("paper-fig11-11").to_dict(), "cosserat-q", None))
    import json

    margin = json.loads((b.OUT / "summary.json").read_text())["meta"]["margin_qm"]
    print(probe("static-clutter-2", bench.generate("static-clutter", 6, seed=0)[2], "cosserat-qm", margin))
