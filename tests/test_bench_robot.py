"""``bench --robot FILE`` (the families generated for another robot, sized to it) and ``bench
--cases DIR`` (scenario files as the cases), with the tables, journal and figures of a family run."""

from __future__ import annotations

import json

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav.bench import registry
from continuum_nav.bench.families import ROBOT_SPEC
from continuum_nav.bench.journal import read_journal
from continuum_nav.bench.runner import without_timing
from continuum_nav.bench.sampling import RADIUS_RANGE

typer = pytest.importorskip("typer")
from typer.testing import CliRunner  # noqa: E402

#: A robot twice the default's size: 3 segments of 0.2 m, body radius 24 mm, tendons at 20 mm.
BIG = {"segments": 3, "length": 0.2, "tendon_offset": 0.02, "radius": 0.024}
#: Every family that accepts another robot.
OPEN = [f for f in registry.names() if registry.family(f).fixed_robot is None]


@pytest.fixture(scope="module")
def app(bench_app):
    return bench_app


def _robot_file(tmp_path, table: dict, name: str = "arm.toml"):
    lines = ["[robot]"] + [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _bench(app, *args):
    return CliRunner().invoke(app, ["bench", *map(str, args)])


def _rows(out):
    pq = pytest.importorskip("pyarrow.parquet")
    return without_timing(pq.read_table(out / "cases.parquet").to_pylist())


@pytest.mark.parametrize("family", OPEN)
def test_the_default_robot_given_as_a_table_gives_the_default_cases(family):
    """Scale 1: the same goals, obstacles and durations as without a robot (seeded results kept)."""
    plain = registry.generate(family, 2, 0)
    given = registry.generate(family, 2, 0, robot=dict(ROBOT_SPEC))
    for a, b in zip(plain, given):
        assert cn.Scenario.from_dict(b).robot().lengths.tolist() == [0.1, 0.1, 0.1]
        assert {k: v for k, v in a.items() if k != "robot"} == {k: v for k, v in b.items() if k != "robot"}


@pytest.mark.parametrize("family", OPEN)
def test_cases_for_a_bigger_robot_are_valid_and_carry_its_robot(family):
    cases = registry.generate(family, 2, 1, robot=BIG)
    for c in cases:
        sc = cn.Scenario.from_dict(c)  # valid
        robot = sc.robot()
        assert robot.lengths.tolist() == [0.2, 0.2, 0.2] and robot.radii.tolist() == [0.024] * 3
        assert cn.Scenario.from_dict(c).to_dict()["robot"]["tendon_offset"] == 0.02


@pytest.mark.parametrize("family", ["static-clutter", "trap", "head-on", "narrow-passage"])
def test_goals_and_obstacles_are_placed_relative_to_the_robot_size(family):
    """On a robot twice as long, goal distances and sphere radii double (the default's ranges x 2)."""
    for robot, scale in ((None, 1.0), (BIG, 2.0)):
        for c in registry.generate(family, 6, 2, robot=robot):
            sc = cn.Scenario.from_dict(c)
            start_tip = sc.robot().tips(np.asarray(c["initial"]["q"], dtype=float))[-1]
            goal = np.asarray(c["goals"][0]["position"])
            dist = float(np.linalg.norm(goal - start_tip))
            assert 0.05 * scale - 1e-5 <= dist <= 0.16 * scale + 1e-5, (family, scale, dist)
            radii = [o["radius"] for o in c["obstacles"]]
            assert all(RADIUS_RANGE[0] * scale - 1e-6 <= r <= RADIUS_RANGE[1] * scale + 1e-6 for r in radii), (family, radii)
    big = registry.generate(family, 6, 2, robot=BIG)
    small = registry.generate(family, 6, 2)
    assert np.mean([o["radius"] for c in big for o in c["obstacles"]]) > 1.5 * np.mean([o["radius"] for c in small for o in c["obstacles"]])


def test_families_with_their_own_robot_refuse_another():
    for f in ("segments-2", "segments-4"):
        with pytest.raises(ValueError, match=r"robot: family .segments-"):
            registry.generate(f, 1, 0, robot=BIG)
    with pytest.raises(ValueError, match=r"robot.*segments"):
        registry.generate("trap", 1, 0, robot={"segments": 0})


def test_cli_bench_robot_writes_tables_journal_and_figures(app, tmp_path):
    robot = _robot_file(tmp_path, BIG, "big arm.toml")
    out = tmp_path / "bench"
    res = _bench(app, "--family", "trap,head-on", "--n", 2, "--robot", robot, "--methods", "guarded,none", "--out", out, "--quiet")
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    assert doc["meta"]["families"] == "trap,head-on" and str(robot) in doc["meta"]["robot"]
    assert {(s["family"], s["method"], s["n"]) for s in doc["summary"]} == {(f, m, n) for f, n in (("trap", 2), ("head-on", 2), ("all", 4)) for m in ("guarded", "none")}
    rows = _rows(out)
    assert len(rows) == 8 and all(r["case"].endswith("@big-arm") for r in rows)
    assert all(r["error"] is None for r in rows)
    head, jrows, bad = read_journal(out / "rows.jsonl")
    assert bad == 0 and len(jrows) == 8
    for name in ("summary.md", "success_collision.png", "clearance.png"):
        assert (out / name).is_file()
    # the cases are kept beside the rows, with the robot: the folder replays on its own
    files = sorted((out / "cases").glob("*.toml"))
    assert len(files) == 4
    assert cn.Scenario.from_file(str(files[0])).robot().lengths.tolist() == [0.2, 0.2, 0.2]
    # a group leaves out the families that keep their own robot; naming one is an error
    bad = _bench(app, "--family", "segments-4", "--robot", robot, "--out", tmp_path / "x", "--quiet")
    assert bad.exit_code == 2 and "segments-4" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_cli_bench_cases_reruns_exported_files_to_the_same_rows(app, tmp_path):
    cases = tmp_path / "cases"
    assert _bench(app, "--family", "trap,moving", "--n", 2, "--export", cases, "--quiet").exit_code == 0
    (cases / "notes.txt").write_text("not a scenario")  # ignored: not .toml / .json
    direct, again = tmp_path / "direct", tmp_path / "again"
    assert _bench(app, "--family", "trap,moving", "--n", 2, "--methods", "guarded,magnetic", "--out", direct, "--quiet").exit_code == 0
    res = _bench(app, "--cases", cases, "--methods", "guarded,magnetic", "--out", again, "--quiet")
    assert res.exit_code == 0, res.output
    key = lambda r: (r["case"], r["method"])  # noqa: E731
    a, b = sorted(_rows(direct), key=key), sorted(_rows(again), key=key)
    assert [key(r) for r in a] == [key(r) for r in b] and len(a) == 8
    for x, y in zip(a, b):
        for k in ("family", "success", "collided", "reached", "ticks", "min_clearance", "path_length"):
            assert x[k] == y[k], (x["case"], x["method"], k)
    doc = json.loads((again / "summary.json").read_text())
    assert doc["meta"]["cases"] == str(cases) and doc["meta"]["n"] == 4
    assert {s["family"] for s in doc["summary"]} == {"trap", "moving", "all"}
    assert (again / "success_collision.png").is_file() and len(read_journal(again / "rows.jsonl")[1]) == 8


def test_cli_bench_cases_of_your_own_are_a_row_each(app, tmp_path):
    own = tmp_path / "mine"
    own.mkdir()
    for name in ("paper-fig11-8", "sinusoid-crossing"):
        sc = cn.scenarios.get(name)
        (own / f"{name}.toml").write_text(sc.to_toml())
    out = tmp_path / "b"
    res = _bench(app, "--cases", own, "--methods", "guarded", "--out", out, "--quiet")
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    assert [(s["family"], s["n"]) for s in doc["summary"]] == [("paper-fig11-8", 1), ("sinusoid-crossing", 1), ("all", 2)]


@pytest.mark.parametrize(
    "setup, args, words",
    [
        (None, ["--cases", "{tmp}/nowhere"], ["nowhere", "folder"]),
        ("empty", ["--cases", "{tmp}/empty"], ["no scenario files"]),
        ("dup", ["--cases", "{tmp}/dup"], ["also the name of"]),
        ("badfile", ["--cases", "{tmp}/badfile"], ["bad.toml", "robot.segments"]),
        (None, ["--cases", "{tmp}", "--family", "trap"], ["--cases", "--family"]),
        (None, ["--n", "1"], ["--family"]),
        ("norobot", ["--family", "trap", "--robot", "{tmp}/norobot.toml"], ["norobot.toml", "[robot]"]),
        ("badrobot", ["--family", "trap", "--robot", "{tmp}/badrobot.toml"], ["badrobot.toml", "robot", "length"]),
    ],
)
def test_cli_bad_cases_and_robots_exit_2_with_one_line(app, tmp_path, setup, args, words):
    if setup == "empty":
        (tmp_path / "empty").mkdir()
    elif setup == "dup":
        (tmp_path / "dup").mkdir()
        text = cn.scenarios.get("paper-fig11-8").to_toml()
        (tmp_path / "dup" / "a.toml").write_text(text)
        (tmp_path / "dup" / "b.toml").write_text(text)
    elif setup == "badfile":
        (tmp_path / "badfile").mkdir()
        (tmp_path / "badfile" / "bad.toml").write_text("[robot]\nsegments = -1\n[[goals]]\nposition = [0, 0, 0.2]\n")
    elif setup == "norobot":
        (tmp_path / "norobot.toml").write_text("name = 'x'\n")
    elif setup == "badrobot":
        _robot_file(tmp_path, {"segments": 3, "length": -0.1}, "badrobot.toml")
    res = _bench(app, *[a.format(tmp=tmp_path) for a in args], "--out", tmp_path / "out", "--quiet")
    assert res.exit_code == 2, res.output
    err = res.stderr.strip().splitlines()
    assert len(err) == 1, err
    for w in words:
        assert w in err[0], (w, err[0])
    assert not (tmp_path / "out" / "summary.json").exists()


def test_a_bench_folder_of_another_robot_replays_its_own_cases(app, tmp_path):
    """``view --bench`` re-simulates a case from OUT/cases/<case>.toml (its id alone would give the
    default robot's case) and reproduces the recorded run."""
    replay = pytest.importorskip("continuum_nav.view.replay")
    out = tmp_path / "bench"
    res = _bench(app, "--family", "head-on", "--n", 1, "--robot", _robot_file(tmp_path, BIG), "--methods", "guarded", "--out", out, "--quiet")
    assert res.exit_code == 0, res.output
    (row,) = replay.bench_cases(out)
    rep, warning = replay.load_bench_case(out, row)
    assert warning is None and row.case.endswith("@arm")
    assert rep is not None
