"""The benchmark suite: seeded families, executors that agree, errors kept, summaries and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav import bench
from continuum_nav.bench.runner import TIMING_COLUMNS, without_timing

SHORT = 1.5  # simulated seconds for the sweeps in these tests


# ----------------------------------------------------------------------------------- helpers


def _clearance(robot, q, case: dict, t: float) -> float:
    """Least body clearance [m] of tendon state q against the case's spheres at time t (refined on
    the continuous backbone, stricter than the generator's sampled check)."""
    return float(cn._core.clearance(robot, q, cn._core.spheres_at(case["obstacles"], [t])[0]))


def test_sphere_motion_matches_the_closed_form():
    """A waypoint sphere moves on the straight line at its speed, then stops (path "once")."""
    ob = {"center": [0.0, 0.0, 0.1], "radius": 0.01, "waypoints": [[0.1, 0.0, 0.1], [0.1, 0.1, 0.1]], "speed": 0.02, "start": 1.0}
    got = cn._core.spheres_at([ob], [0.0, 1.0, 3.5, 7.0, 20.0])[:, 0, :]
    want = [[0.0, 0.0, 0.1], [0.0, 0.0, 0.1], [0.05, 0.0, 0.1], [0.1, 0.02, 0.1], [0.1, 0.1, 0.1]]
    assert np.allclose(got[:, :3], want, atol=1e-15) and np.all(got[:, 3] == 0.01)


# -------------------------------------------------------------------------------- generators


@pytest.mark.parametrize("family", bench.FAMILIES)
def test_generators_are_deterministic_and_independent_of_n(family):
    a = bench.generate(family, 4, seed=3)
    assert a == bench.generate(family, 4, seed=3)
    assert bench.generate(family, 2, seed=3) == a[:2]
    assert bench.make_case(family, 3, 3).scenario == a[3]
    assert [c["name"] for c in a] == [f"{family}-3-{i:04d}" for i in range(4)]
    assert a != bench.generate(family, 4, seed=4)
    # plain data: survives a JSON round trip unchanged
    assert json.loads(json.dumps(a)) == a
    assert {bench.family_of(c) for c in a} == {family}


@pytest.mark.parametrize("family", bench.FAMILIES)
def test_generated_cases_are_valid(family):
    for case in bench.generate_cases(family, 5, seed=11):
        d = case.scenario
        sc = cn.Scenario.from_dict(d)
        assert sc.name == d["name"]
        robot = sc.robot()
        lim = np.asarray(robot.tendon_limits)
        assert np.all(case.q_goal >= lim[:, 0]) and np.all(case.q_goal <= lim[:, 1])
        assert np.all(case.q_start >= lim[:, 0]) and np.all(case.q_start <= lim[:, 1])
        # goal reachable without obstacles: it is the tip of q_goal
        tip = np.asarray(robot.tips(case.q_goal))[-1]
        np.testing.assert_allclose(tip, d["goals"][0]["position"], atol=2e-6)
        # start (during the first seconds) and goal configurations clear of every sphere
        for t in (0.0, 0.5, 1.0, 2.0):
            assert _clearance(robot, case.q_start, d, t) > 0.0, (d["name"], t)
        assert _clearance(robot, case.q_goal, d, d["duration"]) > 0.0, d["name"]
        assert d["stop_at_goal"] is True and d["dt"] == 0.01
        assert 8.0 <= d["duration"] <= 15.0
        assert 1 <= len(d["obstacles"]) <= 6
        for ob in d["obstacles"]:
            assert 0.015 <= ob["radius"] <= 0.04
            if "speed" in ob:
                assert 0.005 <= ob["speed"] <= 0.03
        model = d["sensor"]["obstacle_model"]
        assert model == ("points" if family == "point-cloud" else "spheres")
        if family in ("moving", "head-on"):
            assert all(ob.get("waypoints") for ob in d["obstacles"])
        if family == "narrow-passage":
            assert len(d["obstacles"]) == 2
        if family == "trap":
            # the sphere sits on the straight segment from the start tip to the goal
            a = np.asarray(robot.tips(case.q_start))[-1]
            b = np.asarray(d["goals"][0]["position"])
            c = np.asarray(d["obstacles"][0]["center"])
            u = float(np.clip((c - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1))
            assert np.linalg.norm(a + u * (b - a) - c) < d["obstacles"][0]["radius"]


def test_unknown_family_is_rejected():
    with pytest.raises(ValueError, match="unknown family"):
        bench.generate("nope", 2, 0)


# ----------------------------------------------------------------------------------- runner


@pytest.fixture(scope="module")
def sweep_cases():
    return bench.generate("static-clutter", 2, 0, duration=SHORT) + bench.generate("moving", 2, 0, duration=SHORT)


@pytest.fixture(scope="module")
def inproc_rows(sweep_cases):
    return bench.run_cases(sweep_cases, ["electric", "magnetic"], workers=1, progress=False)


def test_rows_are_complete_and_sorted(inproc_rows, sweep_cases):
    rows = inproc_rows
    assert len(rows) == 2 * len(sweep_cases)
    assert [(r["case"], r["method"]) for r in rows] == sorted((r["case"], r["method"]) for r in rows)
    for r in rows:
        assert set(bench.ROW_COLUMNS) <= set(r)
        assert r["error"] is None, r["error"]
        assert r["success"] == (r["reached"] and not r["collided"])
        assert r["clearance_p5"] <= r["clearance_p50"]
        assert r["min_clearance"] <= r["clearance_p5"] + 1e-12
        assert r["ticks"] >= 1 and r["us_per_tick"] > 0
        assert r["family"] in ("static-clutter", "moving")


def test_process_pool_and_dask_give_the_same_rows(inproc_rows, sweep_cases):
    distributed = pytest.importorskip("distributed")
    pool_rows = bench.run_cases(sweep_cases, "electric,magnetic", workers=2, progress=False)
    assert without_timing(pool_rows) == without_timing(inproc_rows)
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        dask_rows = bench.run_cases(sweep_cases, ["electric", "magnetic"], scheduler=cluster, progress=False)
    assert without_timing(dask_rows) == without_timing(inproc_rows)
    assert all(k in inproc_rows[0] for k in TIMING_COLUMNS)


def test_failing_case_is_reported_not_dropped(sweep_cases, monkeypatch):
    bad = dict(sweep_cases[0], name="broken-case", not_a_key=1)
    cases = [sweep_cases[0], bad]
    for workers in (1, 2):
        rows = bench.run_cases(cases, ["magnetic"], workers=workers, progress=False)
        assert [r["case"] for r in rows] == sorted([sweep_cases[0]["name"], "broken-case"])
        (row,) = [r for r in rows if r["case"] == "broken-case"]
        assert row["error"] is not None and "not_a_key" in row["error"]
        assert ":" in row["error"] and row["success"] is False and row["min_clearance"] is None
        (good,) = [r for r in rows if r["case"] != "broken-case"]
        assert good["error"] is None

    def boom(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(cn.simulation, "simulate", boom)
    (row,) = bench.run_cases(sweep_cases[:1], ["electric"], progress=False)
    assert row["error"] == "RuntimeError: boom"
    summary = bench.summarize([row])
    assert summary[0]["errors"] == 1 and summary[0]["n"] == 1


# ---------------------------------------------------------------------------------- summary


def _fake_row(case, method, **kw):
    row = {c: None for c in bench.ROW_COLUMNS}
    row.update(family="static-clutter", case=case, method=method, seed=0, success=False, error=None)
    row.update(kw)
    return row


def test_summary_and_outputs(tmp_path):
    rows = [
        _fake_row("a", "magnetic", success=True, reached=True, collided=False, min_clearance=0.01,
                  time_to_goal=2.0, path_length=0.1, max_length_change=0.004, us_per_tick=10.0),
        _fake_row("b", "magnetic", success=False, reached=True, collided=True, min_clearance=-0.002,
                  time_to_goal=4.0, path_length=0.2, max_length_change=0.006, us_per_tick=20.0),
        _fake_row("c", "magnetic", success=False, reached=False, collided=False, min_clearance=math.inf,
                  path_length=0.3, max_length_change=0.005, us_per_tick=30.0),
        _fake_row("d", "magnetic", error="ValueError: bad"),
    ]
    (rec,) = bench.summarize(rows)
    assert rec["n"] == 4 and rec["errors"] == 1
    assert rec["success_pct"] == pytest.approx(100 / 3)
    assert rec["collision_pct"] == pytest.approx(100 / 3)
    assert rec["reached_pct"] == pytest.approx(200 / 3)
    assert rec["time_to_goal_mean"] == pytest.approx(3.0) and rec["time_to_goal_median"] == pytest.approx(3.0)
    assert rec["clearance_p50"] == pytest.approx(0.004)  # finite minima only
    assert rec["path_length_mean"] == pytest.approx(0.2)
    assert rec["us_per_tick_mean"] == pytest.approx(20.0)
    paths = bench.write_outputs(rows, tmp_path / "out", throughput={"cases": 4, "cases_per_s": 2.0, "wall_s": 2.0})
    for p in paths.values():
        assert p.exists() and p.stat().st_size > 0
    doc = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert doc["throughput"]["cases_per_s"] == 2.0
    assert doc["summary"][0]["success_pct"] == pytest.approx(100 / 3)
    assert doc["errors"] == [{"case": "d", "method": "magnetic", "error": "ValueError: bad"}]
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "| static-clutter | magnetic | 4 | 1 |" in md
    names = {p.name for p in paths.values()}
    assert {"summary.md", "summary.json", "success_collision.png", "clearance.png"} <= names
    assert names & {"cases.parquet", "cases.csv"}


# -------------------------------------------------------------------------------------- CLI




def test_cli_bench_writes_summaries(bench_app, tmp_path):
    from typer.testing import CliRunner

    out = tmp_path / "bench"
    res = CliRunner().invoke(
        bench_app, ["bench", "--family", "head-on", "--n", "2", "--methods", "magnetic", "--out", str(out), "--seed", "5"]
    )
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    assert doc["throughput"]["cases"] == 2 and doc["throughput"]["cases_per_s"] > 0
    assert doc["meta"]["families"] == "head-on"
    assert [(s["family"], s["method"], s["n"]) for s in doc["summary"]] == [("head-on", "magnetic", 2)]
    assert "| head-on | magnetic | 2 |" in (out / "summary.md").read_text()
    assert "summary.md" in res.stdout


@pytest.mark.parametrize(
    "args, word",
    [(["--family", "nope"], "family"), (["--family", "trap", "--methods", "electric,bogus"], "method")],
)
def test_cli_bad_names_exit_2(bench_app, tmp_path, args, word):
    from typer.testing import CliRunner

    res = CliRunner().invoke(bench_app, ["bench", *args, "--n", "1", "--out", str(tmp_path), "--quiet"])
    assert res.exit_code == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and word in err[0]
    assert not (tmp_path / "summary.json").exists()


def test_package_cli_registers_bench():
    cli = pytest.importorskip("continuum_nav.cli")
    app = getattr(cli, "app", None)
    if app is None:
        pytest.skip("continuum_nav.cli has no app yet")
    from typer.testing import CliRunner

    res = CliRunner().invoke(app, ["bench", "--help"])
    if res.exit_code != 0 and "No such command" in (res.output or ""):
        pytest.skip("continuum_nav.cli does not register bench yet")
    assert res.exit_code == 0, res.output
    assert "--family" in res.output


def test_cli_navigator_overrides(tmp_path):
    from typer.testing import CliRunner

    from continuum_nav.cli import app

    runner = CliRunner()
    out = tmp_path / "b"
    res = runner.invoke(app, ["bench", "--family", "static-clutter", "--n", "2", "--methods", "magnetic", "--out", str(out), "--quiet", "--navigator", "priority=nullspace", "--navigator", "gain=2.0"])
    assert res.exit_code == 0, res.output
    import json

    meta = json.loads((out / "summary.json").read_text())
    assert "priority=nullspace" in json.dumps(meta)
    bad = runner.invoke(app, ["bench", "--family", "static-clutter", "--n", "1", "--out", str(tmp_path / "c"), "--navigator", "gian=2.0"])
    assert bad.exit_code == 2 and "gian" in bad.output and "Traceback" not in bad.output
