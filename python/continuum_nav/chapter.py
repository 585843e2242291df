"""The chapter's experiments, measured: each navigation scenario with no avoidance beside each
method as published and with this project's additions, and the plain-vs-multistage EKF case.

Every figure here is computed from simulated runs (seeded, deterministic): ``benches/chapter_table.py``
writes them to ``docs/chapter/chapter.json`` and the README's chapter table, and
``tests/test_chapter.py`` checks that a fresh run gives the committed numbers.

Definitions (units: m, s; tables show mm):

- body displacement: the largest distance, over the ticks both runs have and over the backbone
  (``Robot.backbone``, 10 points per segment), between the same body point in a run and in the
  no-avoidance run (``method = "none"``, same scenario and seed);
- per position goal, from ``result.tip_error`` and the goal track ``result.goals``: *reached* (the
  tip came within ``goal_tolerance``), *held* (it never left the tolerance again while the goal was
  active; for the last goal, to the end of the run), the worst tip excursion after it was first
  reached, and *at goal at the end* (within tolerance over the last second of the run).
"""

from __future__ import annotations

import json
from typing import Any, Iterable, Sequence

import numpy as np

from . import scenarios
from ._core import Scenario
from .simulation import simulate

#: The navigation scenarios of Figs. 11.8-11.11 and the local-minimum case the chapter names.
NAVIGATION: tuple[str, ...] = ("paper-fig11-8", "paper-fig11-9", "paper-fig11-10", "paper-fig11-11", "local-minimum")

#: The runs of every navigation scenario: (method, profile label, [navigator] overrides). "none"
#: has no repulsion to profile. The like-for-like run is the magnetic field acting on the same
#: point set as the electric method (the closest PSP, ``contact_points = "psp"``); the last run
#: is this project's default navigator.
RUNS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("none", "-", {}),
    ("electric", "published", {"profile": "published"}),
    ("electric", "project", {"profile": "project"}),
    ("magnetic", "published", {"profile": "published"}),
    ("magnetic", "project", {"profile": "project"}),
    ("magnetic", "published, PSPs", {"profile": "published", "contact_points": "psp"}),
    ("guarded", "project", {"profile": "project"}),
)

#: The estimation comparison: the same run with the multistage EKF and all segments at once.
ESTIMATION = "estimation-plain-vs-multistage"



def variant(scenario: Scenario, method: str, **navigator: Any) -> Scenario:
    """The scenario with its navigator's method (and any other [navigator] keys) replaced."""
    d = scenario.to_dict()
    d["navigator"] = {**d.get("navigator", {}), "method": method, **navigator}
    return Scenario.from_dict(d)


def body_displacement(robot: Any, q_a: np.ndarray, q_b: np.ndarray, points_per_segment: int = 10) -> float:
    """Largest distance [m] between the same backbone point in two runs, over their common ticks.

    Args:
        robot: the :class:`continuum_nav.Robot` of both runs.
        q_a, q_b: (T_a, 3N) and (T_b, 3N) true tendon states.
    """
    n = min(len(q_a), len(q_b))
    if n == 0:
        return 0.0
    a = np.asarray(robot.backbone(np.asarray(q_a)[:n], points_per_segment=points_per_segment))
    b = np.asarray(robot.backbone(np.asarray(q_b)[:n], points_per_segment=points_per_segment))
    return float(np.linalg.norm(a - b, axis=-1).max())


def goal_holding(result: Any) -> list[dict[str, Any]]:
    """Per position goal of a recorded run, in order: ``reached``, ``held``, ``excursion`` (the
    largest tip error after first reaching it, while it was active [m]; None if never reached) and
    ``t_reached`` [s]. Goals are told apart by changes of the goal track ``result.goals``."""
    tol = result.scenario.goal_tolerance
    te = np.asarray(result.tip_error)
    g = np.asarray(result.goals)
    if te.size == 0:
        return []
    change = np.r_[True, np.any(np.diff(g, axis=0) != 0, axis=1)]
    starts = np.flatnonzero(change)
    ends = np.r_[starts[1:], te.size]
    out: list[dict[str, Any]] = []
    for s, e in zip(starts, ends):
        seg = te[s:e]
        hit = np.flatnonzero(seg < tol)
        if hit.size == 0:
            out.append({"reached": False, "held": False, "excursion": None, "t_reached": None})
            continue
        after = seg[hit[0] :]
        out.append(
            {
                "reached": True,
                "held": bool((after < tol).all()),
                "excursion": float(after.max()),
                "t_reached": float(result.t[s + hit[0]]),
            }
        )
    return out


def run_row(result: Any, baseline: Any, profile: str) -> dict[str, Any]:
    """The chapter-table record of one run against the no-avoidance run (lengths in m)."""
    m = result.metrics
    goals = goal_holding(result)
    excursions = [gl["excursion"] for gl in goals if gl["excursion"] is not None]
    return {
        "method": m["method"],
        "profile": profile,
        "collided": bool(m["collided"]),
        "min_clearance": float(m["min_clearance"]),
        "body_displacement": body_displacement(result.robot, result.q_true, baseline.q_true),
        "goals_reached": int(m["goals_reached"]),
        "position_goals": int(m["position_goals"]),
        "held_throughout": bool(goals) and all(gl["held"] for gl in goals),
        # the one definition of held (the Rust metrics): reached, and at the goal at the end
        "held": bool(m["held"]),
        "worst_excursion": max(excursions) if excursions else None,
        "max_length_change": float(m["max_length_change"]),
        "time_to_goal": m.get("time_to_goal"),
    }


def scenario_rows(name: str) -> list[dict[str, Any]]:
    """Every run of :data:`RUNS` on built-in scenario ``name`` (its own seed), one record each."""
    sc = scenarios.get(name)
    base = simulate(variant(sc, "none"))
    rows = []
    for method, profile, overrides in RUNS:
        res = base if method == "none" else simulate(variant(sc, method, **overrides))
        rows.append({"scenario": name, "own_method": sc.method, **run_row(res, base, profile)})
    return rows


def estimation_rows(name: str = ESTIMATION) -> list[dict[str, Any]]:
    """The multistage EKF and the plain one (``estimator.all_segments = true``) on the same run:
    the estimate's tip error at the end [m] and averaged over the last second, the largest backbone
    error at the end [m], and when the estimate was ready [s] (None: never)."""
    sc = scenarios.get(name)
    rows = []
    for all_segments in (False, True):
        d = sc.to_dict()
        d["estimator"] = {**d.get("estimator", {}), "all_segments": all_segments}
        res = simulate(Scenario.from_dict(d))
        t = np.asarray(res.t)
        tip = np.linalg.norm(np.asarray(res.tips_est)[:, -1] - np.asarray(res.tips_true)[:, -1], axis=1)
        last = t >= t[-1] - 1.0 + 1e-9
        bb = np.linalg.norm(
            np.asarray(res.robot.backbone(res.q_est[-1])) - np.asarray(res.robot.backbone(res.q_true[-1])), axis=-1
        ).max()
        rows.append(
            {
                "estimator": "all at once" if all_segments else "multistage",
                "all_segments": all_segments,
                "final_tip_error": float(tip[-1]),
                "last_second_tip_error": float(tip[last].mean()),
                "final_backbone_error": float(bb),
                "ready_time": res.metrics.get("ready_time"),
            }
        )
    return rows


def collect(names: Iterable[str] = NAVIGATION) -> dict[str, Any]:
    """All chapter records: ``{"navigation": [...], "estimation": [...]}`` (JSON-ready)."""
    nav = [r for n in names for r in scenario_rows(n)]
    return json.loads(json.dumps({"navigation": nav, "estimation": estimation_rows()}))


# ------------------------------------------------------------------------------------ tables


def _mm(v: float | None, digits: int = 1) -> str:
    return "-" if v is None else f"{1000 * v:.{digits}f}"


def _yn(v: bool) -> str:
    return "yes" if v else "no"


NAV_HEADER = (
    "| scenario | run | collided | min clearance [mm] | body displacement [mm] | goals reached | held throughout | held"
    " | worst tip excursion [mm] | max length change [mm] |"
)


def navigation_table(rows: Sequence[dict[str, Any]]) -> str:
    """The chapter table (Markdown): one line per run, the scenario's own method in bold."""
    lines = [NAV_HEADER, "| --- | --- | --- | --: | --: | --- | --- | --- | --: | --: |"]
    for r in rows:
        run = "none" if r["method"] == "none" else f"{r['method']} ({r['profile']})"
        if r["method"] == r["own_method"] and r["profile"] == "published":
            run = f"**{run}**"
        disp = "-" if r["method"] == "none" else _mm(r["body_displacement"])
        lines.append(
            f"| `{r['scenario']}` | {run} | {_yn(r['collided'])} | {_mm(r['min_clearance'])} | {disp} "
            f"| {r['goals_reached']} of {r['position_goals']} | {_yn(r['held_throughout'])} | {_yn(r['held'])} "
            f"| {_mm(r['worst_excursion'])} | {_mm(r['max_length_change'])} |"
        )
    return "\n".join(lines) + "\n"


def estimation_table(rows: Sequence[dict[str, Any]]) -> str:
    """The plain-vs-multistage table (Markdown)."""
    lines = [
        "| estimator | tip error at the end [mm] | mean over the last second [mm] | worst backbone error at the end [mm] | ready at [s] |",
        "| --- | --: | --: | --: | --: |",
    ]
    for r in rows:
        ready = "never" if r["ready_time"] is None else f"{r['ready_time']:.2f}"
        lines.append(
            f"| {r['estimator']} | {_mm(r['final_tip_error'], 2)} | {_mm(r['last_second_tip_error'], 2)} "
            f"| {_mm(r['final_backbone_error'], 2)} | {ready} |"
        )
    return "\n".join(lines) + "\n"


def findings(data: dict[str, Any]) -> list[str]:
    """Sentences derived from the records (never typed): what the table shows, for the README."""
    nav = data["navigation"]
    out = []
    by = {(r["scenario"], r["method"], r["profile"]): r for r in nav}
    names = list(dict.fromkeys(r["scenario"] for r in nav))
    coll_none = [n for n in names if by[(n, "none", "-")]["collided"]]
    out.append(f"Without avoidance (`method = \"none\"`) {len(coll_none)} of {len(names)} scenarios collide.")
    for n in names:
        own = by[(n, nav[[r["scenario"] for r in nav].index(n)]["own_method"], "published")]
        out.append(
            f"`{n}`, {own['method']} as published: {'collides' if own['collided'] else 'no collision'}, "
            f"min clearance {_mm(own['min_clearance'])} mm, body displaced up to {_mm(own['body_displacement'])} mm "
            f"from the no-avoidance run, {own['goals_reached']} of {own['position_goals']} goals reached"
            + ("" if own["goals_reached"] == own["position_goals"] else " (stuck)")
            + f", {'held throughout' if own['held_throughout'] else 'not held throughout'}"
            + ("" if own["worst_excursion"] is None else f" (worst excursion after reaching {_mm(own['worst_excursion'])} mm)")
            + f", {'held (at the goal at the end)' if own['held'] else 'not held (off the goal at the end)'}."
        )
    both = [
        n
        for n in names
        if all(not by[(n, m, "published")]["collided"] and by[(n, m, "published")]["goals_reached"] == by[(n, m, "published")]["position_goals"] for m in ("electric", "magnetic"))
    ]
    less = [n for n in both if by[(n, "magnetic", "published")]["max_length_change"] < by[(n, "electric", "published")]["max_length_change"]]
    pairs = ", ".join(
        f"`{n}` {_mm(by[(n, 'magnetic', 'published')]['max_length_change'])} vs {_mm(by[(n, 'electric', 'published')]['max_length_change'])} mm"
        for n in both
    )
    out.append(
        f"Lemma 3 (published profile, scenarios where both methods avoid and reach): magnetic extends the segments less "
        f"than electric on {len(less)} of {len(both)} ({pairs})."
    )
    psp = [n for n in both if (n, "magnetic", "published, PSPs") in by]
    psp_ok = [n for n in psp if not by[(n, "magnetic", "published, PSPs")]["collided"]]
    psp_less = [n for n in psp if by[(n, "magnetic", "published, PSPs")]["max_length_change"] < by[(n, "electric", "published")]["max_length_change"]]
    out.append(
        f"Like for like (the magnetic field on the electric method's points, `contact_points = \"psp\"`): no collision on "
        f"{len(psp_ok)} of {len(psp)} of those scenarios, and less extension than electric on {len(psp_less)} of {len(psp)}."
    )
    stuck = [n for n in names if by[(n, "electric", "published")]["goals_reached"] < by[(n, "electric", "published")]["position_goals"]]
    for n in stuck:
        m = by[(n, "magnetic", "published")]
        out.append(
            f"Electric gets stuck on `{n}` ({by[(n, 'electric', 'published')]['goals_reached']} of "
            f"{by[(n, 'electric', 'published')]['position_goals']} goals); magnetic reaches {m['goals_reached']} of {m['position_goals']}."
        )
    est = {r["estimator"]: r for r in data["estimation"]}
    ms, plain = est["multistage"], est["all at once"]
    out.append(
        f"Estimation (`{ESTIMATION}`): the multistage EKF ends {_mm(ms['final_tip_error'], 2)} mm off at the tip, "
        f"all segments at once {_mm(plain['final_tip_error'], 2)} mm "
        + ("(it diverges)" if plain["final_tip_error"] > 10 * max(ms["final_tip_error"], 1e-6) else "(no divergence)")
        + "; ready at "
        + ("never" if ms["ready_time"] is None else f"{ms['ready_time']:.2f} s")
        + " (multistage) and "
        + ("never" if plain["ready_time"] is None else f"{plain['ready_time']:.2f} s")
        + " (all at once); docs/estimation.md has the distribution over random poses and seeds."
    )
    return out


def markdown(data: dict[str, Any]) -> str:
    """The README block: both tables and the derived findings."""
    parts = [navigation_table(data["navigation"]), "", *[f"- {s}" for s in findings(data)], "", estimation_table(data["estimation"])]
    return "\n".join(parts)


__all__ = [
    "ESTIMATION",
    "NAVIGATION",
    "RUNS",
    "body_displacement",
    "collect",
    "estimation_rows",
    "estimation_table",
    "findings",
    "goal_holding",
    "markdown",
    "navigation_table",
    "run_row",
    "scenario_rows",
    "variant",
]
