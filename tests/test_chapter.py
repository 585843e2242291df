"""The chapter's experiments need avoidance, and its qualitative statements hold, as tests that fail
when avoidance is switched off; the README's chapter table is the committed data, which a fresh run
reproduces (benches/chapter_table.py regenerates both)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav import chapter

ROOT = Path(__file__).resolve().parents[1]
FIGS = ["paper-fig11-8", "paper-fig11-9", "paper-fig11-10", "paper-fig11-11"]


@pytest.fixture(scope="module")
def data():
    return chapter.collect()


def _rows(data, name):
    return {(r["method"], r["profile"]): r for r in data["navigation"] if r["scenario"] == name}


@pytest.mark.parametrize("name", chapter.NAVIGATION)
def test_without_avoidance_the_body_collides(data, name):
    none = _rows(data, name)[("none", "-")]
    assert none["collided"] and none["min_clearance"] < -0.003


@pytest.mark.parametrize("name", FIGS)
def test_the_figures_method_as_published_avoids_with_the_body_pushed(data, name):
    sc = cn.scenarios.get(name)
    assert sc.to_dict()["navigator"]["profile"] == "published"
    own = _rows(data, name)[(sc.method, "published")]
    assert not own["collided"] and own["min_clearance"] > 0
    assert own["body_displacement"] >= 0.01  # visibly pushed: >= 1 cm against the no-avoidance run
    assert own["goals_reached"] == own["position_goals"] and own["held"]


@pytest.mark.parametrize("name", FIGS)
def test_blind_robot_collides(name):
    """The same scenario and method with the obstacle sensor off: the avoidance is what saves it."""
    d = cn.scenarios.get(name).to_dict()
    d["sensor"]["obstacle_range"] = 0.0
    assert cn.simulate(cn.Scenario.from_dict(d)).metrics["collided"]


def test_fig11_11_retargets_to_the_initial_tip_at_once(data):
    sc = cn.scenarios.get("paper-fig11-11")
    d = sc.to_dict()
    assert d["goals"][0]["hold"] == 0.0 and d["goals"][0].get("duration") is None
    tip0 = sc.robot().tips(np.array(d["initial"]["q"]))[-1]
    np.testing.assert_allclose(d["goals"][1]["position"], tip0, atol=1e-6)
    res = cn.simulate(sc)
    goals = chapter.goal_holding(res)
    assert len(goals) == 2 and all(g["reached"] and g["held"] for g in goals)
    # the second goal starts the tick after the first was reached
    k = int(np.flatnonzero(np.any(np.diff(res.goals, axis=0) != 0, axis=1))[0])
    assert res.tip_error[k] < sc.goal_tolerance and res.tip_error[k - 1] >= sc.goal_tolerance


def test_lemma3_magnetic_extends_less_where_both_avoid(data):
    checked = 0
    for name in chapter.NAVIGATION:
        rows = _rows(data, name)
        e, m = rows[("electric", "published")], rows[("magnetic", "published")]
        if any(r["collided"] or r["goals_reached"] < r["position_goals"] for r in (e, m)):
            continue
        assert m["max_length_change"] < e["max_length_change"], name
        checked += 1
    assert checked == len(FIGS)


def test_electric_gets_stuck_at_the_local_minimum(data):
    rows = _rows(data, "local-minimum")
    for profile in ("published", "project"):
        assert rows[("electric", profile)]["goals_reached"] == 0 and not rows[("electric", profile)]["collided"]
        assert rows[("magnetic", profile)]["goals_reached"] == 1 and not rows[("magnetic", profile)]["collided"]


def test_multistage_ekf_is_ready_sooner_and_both_converge(data):
    """What the numbers support (docs/estimation.md has the distribution): with acquisition that
    cannot lock itself out both filters converge; the multistage one is ready sooner."""
    est = {r["estimator"]: r for r in data["estimation"]}
    ms, plain = est["multistage"], est["all at once"]
    assert ms["final_tip_error"] < 1e-3 and plain["final_tip_error"] < 1e-3
    assert ms["ready_time"] is not None and plain["ready_time"] is not None
    assert ms["ready_time"] < plain["ready_time"]


def test_like_for_like_point_set_is_the_psps():
    """contact_points = "psp": the magnetic contributing point is one of the electric method's."""
    robot = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
    q = np.zeros(9)
    ball = cn.Spheres([[0.035, 0.0, 0.153, 0.015]])
    psp = cn.Navigator(robot, method="magnetic", contact_points="psp", profile="published")
    bb = cn.Navigator(robot, method="magnetic", contact_points="backbone", profile="published")
    el = cn.Navigator(robot, method="electric", profile="published")
    c_psp = psp.command_info(q, ball)[1]["contact"]
    assert c_psp["sigma"] in psp.psp_sigmas.tolist()
    assert c_psp["sigma"] == el.command_info(q, ball)[1]["contact"]["sigma"]
    assert bb.command_info(q, ball)[1]["contact"]["sigma"] not in psp.psp_sigmas.tolist()
    with pytest.raises(ValueError, match=r"^contact_points: unknown variant 'spine'"):
        cn.Navigator(robot, contact_points="spine")
    with pytest.raises(ValueError, match=r'^priority: expected "sum"'):
        cn.Navigator(robot, method="magnetic", profile="published", priority="nullspace")
    with pytest.raises(ValueError, match=r'^profile: expected "project" for method = "guarded"'):
        cn.Navigator(robot, profile="published")


def test_published_profile_has_no_filter_and_no_cap():
    robot = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
    q = np.zeros(9)
    ball = cn.Spheres([[0.03, 0.0, 0.15, 0.015]])  # 3 mm clearance: the field is strong here
    goal = robot.tips(q)[-1]
    pub = cn.Navigator(robot, method="electric", goal=goal, profile="published").command_info(q, ball)[1]
    proj = cn.Navigator(robot, method="electric", goal=goal).command_info(q, ball)[1]
    assert np.linalg.norm(proj["v_obs"]) <= 0.05 + 1e-12 < np.linalg.norm(pub["v_obs"])
    assert not pub["filtered"]


def _same(a, b, path=""):
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, (int, float)):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), (path, a, b)
    else:
        assert a == b, (path, a, b)


def test_committed_chapter_data_is_reproduced_and_is_the_readme_table(data):
    committed = json.loads((ROOT / "docs" / "chapter" / "chapter.json").read_text())
    assert committed.pop("script") == "benches/chapter_table.py"
    _same(data, committed)
    from continuum_nav.bench.blocks import PAGES

    readme = (ROOT / PAGES["chapter-table"][0]).read_text()
    begin, end = "<!-- chapter-table:begin -->\n", "<!-- chapter-table:end -->"
    block = readme[readme.index(begin) + len(begin) : readme.index(end)]
    assert block == chapter.markdown(committed)
