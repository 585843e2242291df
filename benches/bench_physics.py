"""The Cosserat-rod plant against the constant-curvature plant: estimation, navigation, cost.

Runs the chapter's scenarios (``paper-fig11-*``) and seeded benchmark cases
(:func:`continuum_nav.bench.generate`, ``--per-family`` of each family) on

* ``cc``: the constant-curvature plant (the Rust loop; the estimator's own model),
* ``cosserat``: the Cosserat rod (gravity on, the material below) with the scenario's estimator
  settings (process noise 1e-10 m^2 per tick),
* ``cosserat-q``: the same rod with the estimator's process noise raised to ``PROCESS_NOISE``
  (the measured per-tick model residual ``q[k+1] - q[k] - dt u[k]`` of the rod is reported
  beside it),
* ``cosserat-qm``: as ``cosserat-q`` with the safety filter's margin (``navigator.barrier_margin``,
  4 mm) widened by the p90 over the ``cosserat-q`` benchmark runs of their per-tick p99
  distance of the estimated from the real backbone (a second stage, after the first),

and writes ``docs/physics/summary.json`` and ``docs/physics/summary.md``: per set and plant, the
estimator's tip and backbone RMSE (after convergence), collisions and goals reached out of n, the
shape error of the rod against the constant-curvature model of its own measured tendon
deviations, and the plant's cost per control tick.

    python benches/bench_physics.py [--per-family 6] [--workers 2] [--variants cc,cosserat,cosserat-q,cosserat-qm]
        [--reuse docs/physics/summary.json --reuse-variants cc,cosserat,cosserat-q]  # rerun the rest only
    python benches/bench_physics.py --cost      # the plant's cost per tick alone (docs/physics/cost.json)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "physics"

#: The rod of every Cosserat run: a solid soft rod of the body radius (12 mm), E = 2 MPa, 10
#: elements per segment, tendons as springs of 5e4 N/m, up to 50 N, gravity along -z.
PLANT: dict[str, Any] = {
    "model": "cosserat",
    "youngs_modulus": 2e6,
    "poisson_ratio": 0.5,
    "density": 1100.0,
    "rod_radius": 0.0,
    "damping": 5.0,
    "gravity": True,
    "elements_per_segment": 10,
    "tension_gain": 5e4,
    "max_tension": 50.0,
}
PROCESS_NOISE = 1e-8  #: [m^2 per tick] estimator process noise of the cosserat-q variant
VARIANTS = ("cc", "cosserat", "cosserat-q", "cosserat-qm")
CHAPTER = ("paper-fig11-7", "paper-fig11-8", "paper-fig11-9", "paper-fig11-10", "paper-fig11-11")
METRICS = ("collided", "min_clearance", "reached", "goals_reached", "position_goals", "tip_rmse", "backbone_rmse",
           "final_tip_error", "rejected_readings", "us_per_tick", "plant_us_per_tick", "rod_steps_per_tick",
           "shape_error_rms", "shape_error_max", "max_penetration", "max_tension", "ready_time",
           "body_error_p99", "body_error_max")
DEFAULT_MARGIN = 0.004  #: [m] the navigator's default barrier_margin
MARGIN_PERCENTILE = 90  #: cosserat-qm margin: default + this percentile over runs of their p99 body error


def _variant(d: dict[str, Any], variant: str, margin: float | None) -> dict[str, Any]:
    d = json.loads(json.dumps(d))
    if variant == "cc":
        d["plant"] = {"model": "constant-curvature"}
    else:
        d["plant"] = dict(PLANT)
        if variant in ("cosserat-q", "cosserat-qm"):
            d.setdefault("estimator", {})["process_noise"] = PROCESS_NOISE
        if variant == "cosserat-qm":
            d.setdefault("navigator", {})["barrier_margin"] = margin
    return d


def run_case(job: tuple[str, str, dict[str, Any], str, float | None]) -> dict[str, Any]:
    """One (set, name, scenario dict, variant, margin): the metrics, model residual, wall time."""
    import continuum_nav as cn

    set_name, name, d, variant, margin = job
    sc = cn.Scenario.from_dict(_variant(d, variant, margin))
    t0 = time.perf_counter()
    r = cn.simulate(sc)
    wall = time.perf_counter() - t0
    m = {k: r.metrics.get(k) for k in METRICS}
    ready = np.asarray(r.ready[:-1], dtype=bool)
    resid = r.q_true[1:] - r.q_true[:-1] - sc.dt * r.commands[:-1]
    m["model_residual_var"] = float((resid[ready] ** 2).mean()) if ready.any() else None
    # Estimation bias: mean of the estimated minus the real tip of the last segment (after ready).
    rd = np.asarray(r.ready, dtype=bool)
    m["tip_bias"] = (r.tips_est[rd, -1] - r.tips_true[rd, -1]).mean(axis=0).tolist() if rd.any() else None
    return {"set": set_name, "name": name, "variant": variant, "wall_s": wall, "ticks": r.n_ticks, **m}


def jobs(per_family: int, variants: list[str], margin: float | None = None) -> list[tuple[str, str, dict[str, Any], str, float | None]]:
    import continuum_nav as cn
    from continuum_nav import bench

    out = []
    for name in CHAPTER:
        d = cn.scenarios.get(name).to_dict()
        out += [("chapter", name, d, v, margin) for v in variants]
    for fam in bench.FAMILIES:
        for i, d in enumerate(bench.generate(fam, per_family, seed=0)):
            out += [("benchmark", f"{fam}-{i}", d, v, margin) for v in variants if v != "cosserat"]
    return out


def _median(xs: list[Any]) -> float | None:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.median(xs)) if xs else None


def _pct(xs: list[Any], p: float) -> float | None:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.percentile(xs, p)) if xs else None


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    groups: dict[str, dict[str, Any]] = {}
    for key in sorted({(r["set"], r["variant"]) for r in rows}):
        g = [r for r in rows if (r["set"], r["variant"]) == key]
        groups[f"{key[0]}/{key[1]}"] = {
            "n": len(g),
            "collisions": sum(bool(r["collided"]) for r in g),
            "all_goals_reached": sum(bool(r["reached"]) for r in g if r["position_goals"]),
            "with_position_goals": sum(1 for r in g if r["position_goals"]),
            "goals_reached": sum(r["goals_reached"] for r in g),
            "position_goals": sum(r["position_goals"] for r in g),
            "tip_rmse_median": _median([r["tip_rmse"] for r in g]),
            "tip_rmse_p90": _pct([r["tip_rmse"] for r in g], 90),
            "backbone_rmse_median": _median([r["backbone_rmse"] for r in g]),
            "backbone_rmse_p90": _pct([r["backbone_rmse"] for r in g], 90),
            "min_clearance_median": _median([r["min_clearance"] for r in g]),
            "min_clearance_p5": _pct([r["min_clearance"] for r in g], 5),
            "min_clearance_min": min([r["min_clearance"] for r in g], default=None),
            "rejected_readings_total": sum(int(r["rejected_readings"] or 0) for r in g),
            "shape_error_rms_median": _median([r.get("shape_error_rms") for r in g]),
            "shape_error_max_max": max([r["shape_error_max"] for r in g if r.get("shape_error_max") is not None], default=None),
            "max_penetration_max": max([r["max_penetration"] for r in g if r.get("max_penetration") is not None], default=None),
            "model_residual_var_median": _median([r.get("model_residual_var") for r in g]),
            "body_error_p99_p99": _pct([r.get("body_error_p99") for r in g], 99),
            "body_error_max_max": max([r["body_error_max"] for r in g if r.get("body_error_max") is not None], default=None),
            "plant_us_per_tick_median": _median([r.get("plant_us_per_tick") for r in g]),
            "plant_us_per_tick_p99": _pct([r.get("plant_us_per_tick") for r in g], 99),
            "rod_steps_per_tick": _median([r.get("rod_steps_per_tick") for r in g]),
            "wall_ms_per_tick_median": _median([1e3 * r["wall_s"] / r["ticks"] for r in g]),
        }
    return groups


def _fmt(v: Any, scale: float = 1.0, nd: int = 2) -> str:
    return "-" if v is None else f"{v * scale:.{nd}f}"


def write(rows: list[dict[str, Any]], meta: dict[str, Any]) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    groups = summarise(rows)
    (OUT / "summary.json").write_text(json.dumps({"meta": meta, "groups": groups, "runs": rows}, indent=1, default=float))
    lines = [
        "# Cosserat-rod plant vs constant-curvature plant",
        "",
        f"Made by `benches/bench_physics.py` ({meta['machine']}, {meta['date']}, {meta['wall_s']:.0f} s wall, "
        f"{meta['workers']} workers{'; rows of ' + meta['reused'] + ' kept from its previous run (--reuse)' if meta.get('reused') else ''}). Rod: {json.dumps(PLANT)}; `cosserat-q` raises the estimator's process noise "
        f"to {PROCESS_NOISE:g} m^2 per tick; `cosserat-qm` also widens the safety margin to "
        f"{_fmt(meta.get('margin_qm'), 1e3)} mm. RMSE after the estimate is ready; shape error = rod segment tips "
        "against the constant-curvature tips of the tendon deviations measured on the rod; body error = per tick, the "
        "largest distance of the estimated backbone from the rod's (p99 over ticks, p99 over runs / max).",
        "",
        "| set / plant | n | collisions | all goals reached | goals reached | tip RMSE median (p90) [mm] | backbone RMSE median (p90) [mm] | "
        "min clearance min / p5 / median [mm] | rejected readings | shape error rms median / max [mm] | body error p99 / max [mm] | max penetration [mm] | plant ms/tick median (p99) | rod steps/tick |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k, g in groups.items():
        lines.append(
            f"| {k} | {g['n']} | {g['collisions']}/{g['n']} | {g['all_goals_reached']}/{g['with_position_goals']} | "
            f"{g['goals_reached']}/{g['position_goals']} | {_fmt(g['tip_rmse_median'], 1e3)} ({_fmt(g['tip_rmse_p90'], 1e3)}) | "
            f"{_fmt(g['backbone_rmse_median'], 1e3)} ({_fmt(g['backbone_rmse_p90'], 1e3)}) | {_fmt(g['min_clearance_min'], 1e3, 1)} / {_fmt(g['min_clearance_p5'], 1e3, 1)} / {_fmt(g['min_clearance_median'], 1e3, 1)} | "
            f"{g['rejected_readings_total']} | {_fmt(g['shape_error_rms_median'], 1e3)} / {_fmt(g['shape_error_max_max'], 1e3)} | "
            f"{_fmt(g['body_error_p99_p99'], 1e3)} / {_fmt(g['body_error_max_max'], 1e3)} | "
            f"{_fmt(g['max_penetration_max'], 1e3)} | {_fmt(g['plant_us_per_tick_median'], 1e-3, 1)} ({_fmt(g['plant_us_per_tick_p99'], 1e-3, 1)}) | "
            f"{_fmt(g['rod_steps_per_tick'], 1, 0)} |")
    lines += ["", "Per run (chapter scenarios):", "",
              "| scenario | plant | collided | goals | tip RMSE [mm] | backbone RMSE [mm] | min clearance [mm] | rejected | tip bias [mm] |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["set"] != "chapter":
            continue
        bias = "-" if r["tip_bias"] is None else "(" + ", ".join(f"{1e3 * b:.1f}" for b in r["tip_bias"]) + ")"
        lines.append(f"| {r['name']} | {r['variant']} | {r['collided']} | {r['goals_reached']}/{r['position_goals']} | "
                     f"{_fmt(r['tip_rmse'], 1e3)} | {_fmt(r['backbone_rmse'], 1e3)} | {_fmt(r['min_clearance'], 1e3, 1)} | "
                     f"{r['rejected_readings']} | {bias} |")
    (OUT / "summary.md").write_text("\n".join(lines) + "\n")


def cost(repeats: int = 3) -> dict[str, Any]:
    """The plant's cost per control tick, alone on the machine: paper-fig11-10 (12 s, 1201 ticks)
    on the Cosserat plant, ``repeats`` times in this process; written to docs/physics/cost.json."""
    import continuum_nav as cn

    sc = cn.Scenario.from_dict(_variant(cn.scenarios.get("paper-fig11-10").to_dict(), "cosserat-q", None))
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = cn.simulate(sc)
        wall = time.perf_counter() - t0
        runs.append({"plant_ms_per_tick": r.metrics["plant_us_per_tick"] / 1e3, "loop_ms_per_tick": 1e3 * wall / r.n_ticks,
                     "estimator_navigator_us_per_tick": r.metrics["us_per_tick"], "rod_steps_per_tick": r.metrics["rod_steps_per_tick"]})
    cc = cn.simulate(cn.Scenario.from_dict(_variant(cn.scenarios.get("paper-fig11-10").to_dict(), "cc", None)))
    out = {"scenario": "paper-fig11-10", "ticks": r.n_ticks, "runs": runs,
           "plant_ms_per_tick_median": float(np.median([x["plant_ms_per_tick"] for x in runs])),
           "loop_ms_per_tick_median": float(np.median([x["loop_ms_per_tick"] for x in runs])),
           "cc_us_per_tick": cc.metrics["us_per_tick"], "load_average_1min": os.getloadavg()[0],
           "machine": f"{platform.machine()} {os.cpu_count()}-core VM", "date": time.strftime("%Y-%m-%d")}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "cost.json").write_text(json.dumps(out, indent=1))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-family", type=int, default=6)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", default="cc,cosserat,cosserat-q,cosserat-qm")
    ap.add_argument("--reuse", default="", help="summary.json of an earlier run whose rows to keep")
    ap.add_argument("--reuse-variants", default="cc,cosserat,cosserat-q", help="which variants' rows --reuse keeps")
    ap.add_argument("--cost", action="store_true", help="only time the plant per tick (docs/physics/cost.json)")
    a = ap.parse_args()
    if a.cost:
        print(json.dumps(cost(), indent=1))
        return
    variants = [v for v in a.variants.split(",") if v]
    for v in variants:
        if v not in VARIANTS:
            raise SystemExit(f"--variants: unknown variant {v!r}; expected one of {', '.join(VARIANTS)}")
    if "cosserat-qm" in variants and "cosserat-q" not in variants:
        raise SystemExit("--variants: cosserat-qm sizes its margin from the cosserat-q runs; add cosserat-q")
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    if a.reuse:  # rows of a previous run (same PLANT and per-family), for the variants not to rerun
        rows = [r for r in json.loads(Path(a.reuse).read_text())["runs"] if r["variant"] in a.reuse_variants.split(",")]
    margin = None
    done = {r["variant"] for r in rows}
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        for stage in ([v for v in variants if v != "cosserat-qm"], [v for v in variants if v == "cosserat-qm"]):
            stage = [v for v in stage if v not in done]
            if not stage:
                continue
            if stage == ["cosserat-qm"]:
                errs = [r["body_error_p99"] for r in rows if r["variant"] == "cosserat-q" and r["set"] == "benchmark"
                        and r["body_error_p99"] is not None]
                # p90 over runs: a run whose estimate broke down (body error of centimetres) is a
                # failure that no margin fixes, and must not set the margin of all the others.
                margin = DEFAULT_MARGIN + float(np.percentile(errs, MARGIN_PERCENTILE))
            todo = jobs(a.per_family, stage, margin)
            # Longest first, so that the pool ends together.
            todo.sort(key=lambda j: (j[3] == "cc", -float(j[2].get("duration", 10.0))))
            rows += list(pool.map(run_case, todo))
    meta = {"machine": f"{platform.machine()} {os.cpu_count()}-core VM", "date": time.strftime("%Y-%m-%d"),
            "wall_s": time.perf_counter() - t0, "workers": a.workers, "per_family": a.per_family, "variants": variants,
            "margin_qm": margin, "reused": a.reuse_variants if a.reuse else ""}
    write(rows, meta)
    print((OUT / "summary.md").read_text())


if __name__ == "__main__":
    main()
