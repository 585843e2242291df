"""The continuum-nav command line: list, run, demo, validate; one-line errors; quiet; crash safety."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

import continuum_nav as cn
from continuum_nav import animation, outputs, plots
from continuum_nav.cli import DEMO_SCENARIOS, app

SHORT = """
name = "short"
description = "a one-second run"
dt = 0.01
duration = 0.6
seed = 1

[[goals]]
position = [0.05, 0.0, 0.25]

[[obstacles]]
center = [0.07, 0.0, 0.15]
radius = 0.015
"""

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args))


def _single_error_line(res) -> str:
    assert res.exit_code == 2, (res.exit_code, res.stdout, res.stderr)
    assert "Traceback" not in res.stdout + res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    return lines[0]


@pytest.fixture
def short_file(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


@pytest.fixture
def short_builtins(monkeypatch):
    """Built-in scenarios cut to 0.3 s, so that `run NAME` and `demo` stay quick."""
    original = cn.scenarios.get

    def get(name):
        d = original(name).to_dict()
        d["duration"] = 0.3
        return cn.Scenario.from_dict(d)

    monkeypatch.setattr(cn.scenarios, "get", get)
    return get


def test_list_shows_every_builtin_scenario():
    res = invoke("list")
    assert res.exit_code == 0, res.stderr
    for name in cn.scenarios.names():
        assert name in res.stdout


def test_validate_ok(short_file):
    res = invoke("validate", str(short_file))
    assert res.exit_code == 0, res.stderr
    assert res.stdout.startswith("OK") and "short" in res.stdout and "1 obstacle" in res.stdout


def test_validate_bad_value_is_one_line_naming_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace("radius = 0.015", "radius = 0"))
    line = _single_error_line(invoke("validate", str(bad)))
    assert str(bad) in line and "obstacles[0].radius" in line and "positive" in line


def test_validate_misspelt_key_is_named(tmp_path):
    bad = tmp_path / "typo.toml"
    bad.write_text(SHORT.replace("duration = 0.6", "duraton = 0.6"))
    line = _single_error_line(invoke("validate", str(bad)))
    assert str(bad) in line and "duraton" in line


def test_validate_missing_file():
    line = _single_error_line(invoke("validate", "no/such/file.toml"))
    assert "no/such/file.toml" in line


def test_run_unknown_name_lists_the_known_ones():
    line = _single_error_line(invoke("run", "no-such-scenario"))
    assert "no-such-scenario" in line
    assert all(name in line for name in cn.scenarios.names())


def test_run_bad_options_exit_2(short_file):
    assert "--method" in _single_error_line(invoke("run", str(short_file), "--method", "gravity"))
    _single_error_line(invoke("run", str(short_file), "--no-such-option"))
    _single_error_line(invoke("run", str(short_file), "--seed", "minus-one"))


def test_run_file_quiet_prints_nothing_and_writes_outputs(short_file, tmp_path):
    out = tmp_path / "out"
    res = invoke("run", str(short_file), "--seed", "5", "--out", str(out), "--quiet", "--no-mcap")
    assert res.exit_code == 0, res.stderr
    assert res.stdout == "" and res.stderr == ""
    names = {p.name for p in out.iterdir()}
    assert names == {v for k, v in outputs.OUTPUT_FILES.items() if k not in ("animation", "video", "mcap")}
    fresh = cn.simulate(cn.Scenario.from_toml(SHORT), seed=5)
    written = json.loads((out / "metrics.json").read_text())
    expect = json.loads(json.dumps(outputs.json_safe(fresh.metrics)))
    assert {k: v for k, v in written.items() if not k.endswith("us_per_tick")} == {
        k: v for k, v in expect.items() if not k.endswith("us_per_tick")}


def test_run_prints_summary_and_where_files_went(short_file, tmp_path):
    out = tmp_path / "loud"
    res = invoke("run", str(short_file), "--method", "electric", "--out", str(out), "--animate", "--format", "gif")
    assert res.exit_code == 0, res.stderr
    assert "min clearance" in res.stdout and "electric" in res.stdout and str(out) in res.stdout
    for name in ("metrics.json", "animation.gif", "run.mcap", "trajectory.parquet"):
        assert name in res.stdout and (out / name).is_file()
    assert "electric" in (out / "scenario.toml").read_text()


def test_run_builtin_name_default_out_dir(short_builtins, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name = cn.scenarios.names()[0]
    res = invoke("run", name, "--method", "magnetic", "--quiet", "--no-mcap")
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "continuum-nav-out" / f"{name}-magnetic" / "metrics.json").is_file()


def test_run_whose_writer_fails_leaves_no_out_dir(short_file, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise OSError("no space left on device")

    monkeypatch.setattr(plots, "clearance_figure", boom)
    out = tmp_path / "never"
    res = invoke("run", str(short_file), "--out", str(out), "--quiet")
    assert res.exit_code == 1
    assert "Traceback" not in res.stderr and "no space left" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == [short_file]


def test_run_animate_picks_mp4_only_with_ffmpeg_and_passes_fps_and_speed(short_file, short_builtins, tmp_path, monkeypatch):
    calls = []

    def fake_animate(result, path, **kw):
        calls.append((path.name, kw))
        path.write_bytes(b"x")
        return 1

    monkeypatch.setattr(animation, "animate", fake_animate)
    monkeypatch.setattr(animation, "ffmpeg_exe", lambda: None)
    for name in ("snapshot_figure", "clearance_figure", "estimation_figure"):  # not under test here: quick
        monkeypatch.setattr(plots, name, lambda result, path=None: path.write_bytes(b"png"))
    res = invoke("run", str(short_file), "--out", str(tmp_path / "a"), "--animate", "--fps", "12.5", "--speed", "2",
                 "--quiet", "--no-mcap")
    assert res.exit_code == 0, res.stderr
    assert calls == [("animation.gif", {"fps": 12.5, "speed": 2.0})]
    assert (tmp_path / "a" / "animation.gif").is_file() and not (tmp_path / "a" / "animation.mp4").exists()
    err = _single_error_line(invoke("run", str(short_file), "--animate", "--format", "mp4", "--out", str(tmp_path / "b")))
    assert "ffmpeg" in err and not (tmp_path / "b").exists()

    monkeypatch.setattr(animation, "ffmpeg_exe", lambda: "/opt/ffmpeg")
    calls.clear()
    res = invoke("run", str(short_file), "--out", str(tmp_path / "c"), "--animate", "--quiet", "--no-mcap")
    assert res.exit_code == 0, res.stderr
    assert calls == [("animation.mp4", {"fps": None, "speed": 1.0})]
    calls.clear()
    res = invoke("run", str(short_file), "--out", str(tmp_path / "d"), "--animate", "--format", "gif", "--quiet", "--no-mcap")
    assert res.exit_code == 0 and calls == [("animation.gif", {"fps": None, "speed": 1.0})]
    for bad in (["--fps", "0"], ["--speed", "-1"], ["--format", "avi"]):
        assert bad[0] in _single_error_line(invoke("run", str(short_file), "--animate", *bad, "--out", str(tmp_path / "e")))
        assert bad[0] in _single_error_line(invoke("demo", *bad, "--out", str(tmp_path / "e")))
    calls.clear()
    res = invoke("demo", "--out", str(tmp_path / "f"), "--format", "gif", "--speed", "3", "--quiet")
    assert res.exit_code == 0, res.stderr
    assert calls == [("animation.gif", {"fps": None, "speed": 3.0})] * len(DEMO_SCENARIOS)


def test_demo_runs_the_magnetic_paper_scenarios(short_builtins, tmp_path):
    assert set(DEMO_SCENARIOS) <= set(cn.scenarios.names())
    res = invoke("demo", "--out", str(tmp_path / "demo"))
    assert res.exit_code == 0, res.stderr
    for name in DEMO_SCENARIOS:
        d = tmp_path / "demo" / name
        anim = "animation.mp4" if animation.choose_format("auto") == "mp4" else "animation.gif"
        assert (d / anim).is_file() and not (d / ("animation.gif" if anim.endswith("mp4") else "animation.mp4")).exists() and (d / "run.mcap").is_file() and (d / "snapshots.png").is_file()
        assert str(d) in res.stdout
        assert json.loads((d / "metrics.json").read_text())["ticks"] > 0


def test_bench_is_registered_when_available():
    try:
        from continuum_nav.bench.cli import bench_command  # noqa: F401
    except ImportError:
        pytest.skip("bench subpackage not available")
    res = invoke("--help")
    assert res.exit_code == 0 and "bench" in res.stdout
