"""What a new user reaches for: --version, JSON scenario files, --set overrides, benchmark case
ids, bench --export, validate warnings, readable help text, the held row."""

from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

import continuum_nav as cn
from continuum_nav import cli
from continuum_nav.bench import make_case
from continuum_nav.bench.case_ids import case_scenario, parse_case_id
from continuum_nav.cli import app
from continuum_nav.overrides import OverrideError, apply_overrides, parse_key
from continuum_nav.scenario_checks import reach, scenario_warnings

runner = CliRunner()

SHORT = {
    "name": "short-json",
    "dt": 0.01,
    "duration": 0.4,
    "seed": 3,
    "goals": [{"position": [0.05, 0.0, 0.25]}],
    "obstacles": [{"center": [0.07, 0.0, 0.15], "radius": 0.015}],
}


def invoke(*args: str):
    return runner.invoke(app, list(args))


def _error_line(res, code: int = 2) -> str:
    assert res.exit_code == code, (res.exit_code, res.stdout, res.stderr)
    assert "Traceback" not in res.stdout + res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    return lines[0]


@pytest.fixture
def json_file(tmp_path):
    path = tmp_path / "short.json"
    path.write_text(json.dumps(SHORT))
    return path


def test_version_prints_the_package_version():
    res = invoke("--version")
    assert res.exit_code == 0, res.stderr
    assert res.stdout.strip() == f"continuum-nav {cn.__version__}"


# ------------------------------------------------------------------------------ JSON files


def test_validate_json_file(json_file):
    res = invoke("validate", str(json_file))
    assert res.exit_code == 0, res.stderr
    assert res.stdout.startswith("OK") and "short-json" in res.stdout and "1 obstacle" in res.stdout


def test_validate_bad_json_value_names_file_and_key(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**SHORT, "obstacles": [{"center": [0.07, 0.0, 0.15], "radius": 0}]}))
    line = _error_line(invoke("validate", str(bad)))
    assert str(bad) in line and "obstacles[0].radius" in line


def test_run_json_file_writes_the_scenario_that_ran(json_file, tmp_path):
    out = tmp_path / "out"
    res = invoke("run", str(json_file), "--out", str(out), "--no-mcap", "--quiet")
    assert res.exit_code == 0, res.stderr
    ran = cn.Scenario.from_file(out / "scenario.toml")
    assert ran == cn.Scenario.from_dict(SHORT)
    assert json.loads((out / "metrics.json").read_text())["ticks"] == 41


# ----------------------------------------------------------------------------- --set


def test_parse_key_forms():
    assert parse_key("navigator.gain") == ["navigator", "gain"]
    assert parse_key("goals[1].circle.radius") == ["goals", 1, "circle", "radius"]
    assert parse_key("goals.0.position") == ["goals", 0, "position"]
    with pytest.raises(ValueError):
        parse_key("navigator..gain")
    with pytest.raises(ValueError):
        parse_key("0.gain")


def test_apply_overrides_sets_nested_keys_and_lists():
    base = cn.Scenario.from_dict(SHORT)
    sc = apply_overrides(base, ["navigator.gain=2", "navigator.method=electric", "goals[0].position=[0.04, 0.01, 0.26]",
                                "obstacles[1]={\"center\": [0, 0.1, 0.1], \"radius\": 0.02}", "estimator.measurement_noise=4e-6"])
    d = sc.to_dict()
    assert d["navigator"]["gain"] == 2.0 and d["navigator"]["method"] == "electric"
    assert list(d["goals"][0]["position"]) == [0.04, 0.01, 0.26]
    assert list(apply_overrides(sc, ["goals[0].position[2]=0.2"]).to_dict()["goals"][0]["position"]) == [0.04, 0.01, 0.2]
    assert len(d["obstacles"]) == 2 and d["obstacles"][1]["radius"] == 0.02
    assert d["estimator"]["measurement_noise"] == 4e-6
    assert base.to_dict()["navigator"]["gain"] == 3.0  # the scenario given is left as it was


@pytest.mark.parametrize(
    "item, named",
    [
        ("navigator.gain=-1", "navigator.gain"),
        ("navigator.gian=1", "gian"),
        ("goals[4].position=[0,0,0.2]", "goals[4]"),
        ("dt.x=1", "dt"),
        ("gain", "KEY=VALUE"),
    ],
)
def test_bad_override_names_the_item_and_key(item, named):
    with pytest.raises(OverrideError) as e:
        apply_overrides(cn.Scenario.from_dict(SHORT), [item])
    assert str(e.value).startswith(f"--set {item}") and named in str(e.value)


def test_run_set_overrides_reach_the_run(json_file, tmp_path):
    out = tmp_path / "out"
    res = invoke("run", str(json_file), "--set", "duration=0.2", "--set", "navigator.gain=1.5", "--out", str(out), "--no-mcap", "-q")
    assert res.exit_code == 0, res.stderr
    ran = cn.Scenario.from_file(out / "scenario.toml").to_dict()
    assert ran["duration"] == 0.2 and ran["navigator"]["gain"] == 1.5
    assert json.loads((out / "metrics.json").read_text())["ticks"] == 21


def test_run_bad_set_is_one_line_exit_2(json_file):
    line = _error_line(invoke("run", str(json_file), "--set", "sensor.noise=-0.1"))
    assert "--set sensor.noise=-0.1" in line and "sensor.noise" in line


# ------------------------------------------------------------------------ benchmark cases


def test_case_ids_round_trip_to_generated_cases():
    assert parse_case_id("head-on-0-0000") == ("head-on", 0, 0)
    assert parse_case_id("static-clutter-7-12") == ("static-clutter", 7, 12)
    assert parse_case_id("no-such-family-0-0000") is None
    assert parse_case_id("segments-2-0-0001") == ("segments-2", 0, 1)  # a hard family, digits in its name
    assert case_scenario("sweep-in-0-0003")["name"] == "sweep-in-0-0003"
    assert parse_case_id("paper-fig11-8") is None
    assert case_scenario("trap-3-0002") == make_case("trap", 3, 2).scenario
    with pytest.raises(ValueError, match="family"):
        case_scenario("gravity-0-0000")


def test_validate_and_run_take_a_case_id(tmp_path):
    res = invoke("validate", "head-on-0-0001")
    assert res.exit_code == 0, res.stderr
    assert "head-on-0-0001" in res.stdout and "1 obstacle" in res.stdout
    out = tmp_path / "case"
    res = invoke("run", "head-on-0-0001", "--set", "duration=0.2", "--out", str(out), "--no-mcap", "-q")
    assert res.exit_code == 0, res.stderr
    ran = cn.Scenario.from_file(out / "scenario.toml").to_dict()
    expected = make_case("head-on", 0, 1).scenario
    assert ran["obstacles"] == cn.Scenario.from_dict(expected).to_dict()["obstacles"]
    assert ran["name"] == "head-on-0-0001"


def test_unknown_name_mentions_case_ids():
    line = _error_line(invoke("run", "head-on-x-0000"))
    assert "head-on-x-0000" in line and "<family>-<seed>-<index>" in line


def test_bench_export_writes_replayable_scenario_files(tmp_path):
    out = tmp_path / "cases"
    res = invoke("bench", "--family", "trap,moving", "--n", "2", "--navigator", "gain=2", "--export", str(out), "-q")
    assert res.exit_code == 0, res.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["moving-0-0000.toml", "moving-0-0001.toml", "trap-0-0000.toml", "trap-0-0001.toml"]
    sc = cn.Scenario.from_file(out / "moving-0-0001.toml")
    case = make_case("moving", 0, 1).scenario
    assert sc == cn.Scenario.from_dict({**case, "navigator": {**case["navigator"], "gain": 2}})
    assert not (out / "cases.parquet").exists()  # export only: no runs


# ------------------------------------------------------------------------ validate warnings


def _scenario(**kw):
    return cn.Scenario.from_dict({"goals": [{"position": [0.05, 0.0, 0.25]}], **kw})


def test_reach_is_the_longest_straight_arm():
    robot = cn.Robot.uniform(segments=4, length=0.1, tendon_offset=0.01, radius=0.012)
    assert reach(robot) == pytest.approx(4 * (0.1 + 0.015))


def test_no_warnings_for_a_sound_scenario_and_the_builtins():
    assert scenario_warnings(_scenario(obstacles=[{"center": [0.08, 0.0, 0.15], "radius": 0.02}])) == []
    for name in cn.scenarios.names():
        assert scenario_warnings(cn.scenarios.get(name)) == [], name


def test_warns_about_unreachable_goals_by_index():
    sc = _scenario(robot={"segments": 4}, goals=[{"position": [0.05, 0.0, 0.25]}, {"position": [0.5, 0.0, 0.5]},
                                                 {"circle": {"center": [0.0, 0.0, 0.3], "radius": 0.4, "period": 5.0}}])
    w = scenario_warnings(sc)
    assert len(w) == 2 and w[0].startswith("goals[1]:") and "0.707 m" in w[0] and w[1].startswith("goals[2]:")
    # just inside the reach of the straight, fully extended arm: no warning
    assert scenario_warnings(_scenario(goals=[{"position": [0.0, 0.0, 0.344]}])) == []
    assert len(scenario_warnings(_scenario(goals=[{"position": [0.0, 0.0, 0.346]}]))) == 1


def test_warns_about_obstacles_in_collision_at_start():
    obstacles = [
        {"center": [0.1, 0.0, 0.1], "radius": 0.02},  # clear
        {"center": [0.025, 0.0, 0.2], "radius": 0.015},  # overlaps the straight body by 2 mm
        {"center": [0.2, 0.0, 0.2], "radius": 0.02, "waypoints": [[0.0, 0.0, 0.2]], "speed": 0.01},  # clear at t = 0
    ]
    w = scenario_warnings(_scenario(obstacles=obstacles))
    assert len(w) == 1 and w[0].startswith("obstacles[1]:") and "-2.0 mm" in w[0]
    # the initial configuration is the one judged: bent away from +x, the body clears the sphere
    q = [0.006, -0.003, -0.003] * 3
    assert scenario_warnings(_scenario(obstacles=obstacles[1:2], initial={"q": q})) == []


def test_validate_prints_warnings_and_exits_0(tmp_path):
    path = tmp_path / "far.toml"
    path.write_text('[[goals]]\nposition = [0.5, 0.0, 0.5]\n[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.02\n')
    res = invoke("validate", str(path))
    assert res.exit_code == 0, res.stderr
    assert res.stdout.startswith("OK")
    lines = res.stderr.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"continuum-nav: warning: {path}: goals[0]:") and "unreachable" in lines[0]
    assert lines[1].startswith(f"continuum-nav: warning: {path}: obstacles[0]: starts in collision")


# ------------------------------------------------------------------------------ help text


@pytest.mark.parametrize("command", ["run", "demo", "validate", "bench", "list", "view", "ros sim", "ros navigator"])
def test_help_keeps_brackets_and_shows_no_type_metavars_for_flags(command):
    res = runner.invoke(app, [*command.split(), "--help"], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.stderr
    assert "<bool>" not in res.stdout
    # no line (option or argument) shows a Python type where a name belongs
    assert not re.search(r"<(str|int|float|path|int range|float range|list\[str\])>", res.stdout), res.stdout
    if command == "demo":
        assert "Parent folder (default: ./continuum-nav-out)." in res.stdout
    if command == "bench":
        assert "Override a navigator key" in res.stdout and "--export DIR" in res.stdout


def test_summary_prints_held_next_to_reached(capsys):
    class Fake:
        method, seed = "magnetic", 0
        metrics = {"reached": True, "held": False, "final_tip_error": 0.0095, "collided": False}

    cli._Reporter(quiet=False).summary(Fake(), "x", {}, cli.DEFAULT_OUT)
    out = capsys.readouterr().out.splitlines()
    rows = [ln.split()[0:2] for ln in out]
    i = rows.index(["reached", "goal"])
    assert rows[i + 1] == ["held", "goal"] and out[i + 1].split()[-1] == "no"


def test_summary_shows_the_metrics_one_held(capsys):
    """The summary prints the Rust metrics' held and success (reached, and the tip within the
    goal tolerance at the end; and no collision) for a run that holds and one that drifted off."""
    d = cn.scenarios.get("paper-fig11-10").to_dict()
    d["duration"] = 3.0
    result = cn.simulate(cn.Scenario.from_dict(d))
    m = result.metrics
    assert m["held"] == (bool(m["reached"]) and m["final_tip_error"] < result.scenario.goal_tolerance)
    cli._Reporter(quiet=False).summary(result, "x", {}, cli.DEFAULT_OUT)
    out = capsys.readouterr().out.splitlines()
    row = next(ln for ln in out if ln.startswith("held goal"))
    assert row.split()[-1] == ("yes" if m["held"] else "no")

    class Drifted:  # reached, then drifted out of the 5 mm tolerance
        method, seed, scenario = "magnetic", 0, None
        metrics = {"reached": True, "held": False, "success": False, "final_tip_error": 0.0095, "collided": False}

    cli._Reporter(quiet=False).summary(Drifted(), "x", {}, cli.DEFAULT_OUT)
    out = capsys.readouterr().out.splitlines()
    assert next(ln for ln in out if ln.startswith("held goal")).split()[-1] == "no"
    assert next(ln for ln in out if ln.startswith("reached goal")).split()[-1] == "yes"
