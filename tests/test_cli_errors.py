"""Every bad input to the command line is one ``continuum-nav: error:`` line on stderr naming what
to change, exit status 2, at once: no traceback, no hang, no abort, no Rust type names.

The commands run in a subprocess (``python -m continuum_nav.cli``) with a timeout, so a command
that blocks on a FIFO or grows without bound on /dev/zero fails the test instead of hanging it.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import continuum_nav as cn

GOAL = "[[goals]]\nposition = [0.05, 0.0, 0.25]\n"
#: Rust and Python type names that must not reach a user.
LEAKS = re.compile(r"\b(f64|f32|usize|u64|u32|u8|i64|i32|sequence|TypeError|UnicodeEncodeError|Traceback)\b")


def cli(*args: str, cwd: Path | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(cn.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "continuum_nav.cli", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=cwd, env=env)


def one_error(out: subprocess.CompletedProcess, *needles: str) -> str:
    """The single error line of ``out`` (exit status 2), which contains every needle."""
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert out.returncode == 2, (out.returncode, out.stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith("continuum-nav: error: "), out.stderr[-2000:]
    assert not LEAKS.search(lines[0]), lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# ------------------------------------------------------------------------------ files that are no files


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("command", ["run", "validate", "view"])
def test_fifo_is_refused_at_once(command, fifo):
    one_error(cli(command, str(fifo), timeout=30), str(fifo), "regular", "FIFO")


@pytest.mark.parametrize("command", ["run", "validate", "view"])
def test_device_is_refused_at_once(command):
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    one_error(cli(command, "/dev/zero", timeout=30), "/dev/zero", "regular", "character device")


@pytest.mark.parametrize("command", ["run", "validate"])
def test_folder_and_long_name_and_missing_file(command, tmp_path):
    one_error(cli(command, str(tmp_path)), "regular", "folder")
    long = "a" * 300 + ".toml"
    one_error(cli(command, long, cwd=tmp_path), "too long", "255 bytes")
    one_error(cli(command, str(tmp_path / "missing.toml")), "missing.toml", "no such scenario file")


def test_binary_and_oversized_scenario_files(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    one_error(cli("run", str(binary)), "binary.toml", "UTF-8")
    big = tmp_path / "big.toml"
    with big.open("wb") as fh:
        fh.truncate(17 << 20)  # sparse: 17 MiB of NULs
    one_error(cli("validate", str(big)), "big.toml", "at most 16 MiB")


# ------------------------------------------------------------------------------ sizes that used to abort


def _spheres(n: int) -> str:
    return "".join(f"[[obstacles]]\ncenter = [{0.5 + 0.01 * (i % 50):.3f}, {0.01 * (i // 50):.3f}, 0.5]\nradius = 0.001\n" for i in range(n))


@pytest.mark.parametrize("command", ["validate", "run"])
def test_record_too_large_names_duration(command, tmp_path):
    # 1000 spheres for 1e6 ticks: 32 GB of record (the recorder used to reserve it and abort)
    path = tmp_path / "huge.toml"
    path.write_text(f"duration = 1e4\n{GOAL}{_spheres(1000)}")
    assert 40_000 < path.stat().st_size < 80_000
    line = one_error(cli(command, str(path), "--no-mcap") if command == "run" else cli(command, str(path)),
                     "huge.toml: duration:", "2 GiB", "dt")
    assert "1000 obstacles" in line
    path.write_text(f"duration = 1e4\n[robot]\nsegments = 100\n{GOAL}")
    one_error(cli(command, str(path)), "duration:", "100 segments")


def test_long_run_that_fits_is_accepted(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(f"duration = 1e4\n{GOAL}")  # 1e6 ticks of 3 segments: ~0.5 GB
    out = cli("validate", str(path))
    assert out.returncode == 0, out.stderr


# ------------------------------------------------------------------------------ options and journals


def test_set_with_deeply_nested_json(tmp_path):
    one_error(cli("run", "paper-fig11-7", "--set", "name=" + "[" * 100_000, "--out", str(tmp_path)), "--set name=", "nested at most")
    one_error(cli("run", "paper-fig11-7", "--set", "name=" + "[" * 40 + "]" * 40, "--out", str(tmp_path)), "nested at most")


def test_set_number_as_boolean_and_boolean_as_number(tmp_path):
    one_error(cli("run", "paper-fig11-7", "--set", "stop_at_goal=1", "--out", str(tmp_path)), "stop_at_goal", "boolean")
    one_error(cli("run", "paper-fig11-7", "--set", "robot.segments=true", "--out", str(tmp_path)), "robot.segments", "number")


def test_set_lone_surrogate(tmp_path):
    one_error(cli("run", "paper-fig11-7", "--set", 'name="\\ud800"', "--out", str(tmp_path)), "name:", "valid Unicode")


def _bench(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return cli("bench", "--family", "head-on", "--n", "1", "--methods", "none", "--out", str(out), "--quiet", *extra, timeout=120)


def test_bench_resume_over_binary_journal(tmp_path):
    (tmp_path / "rows.jsonl").write_bytes(bytes(range(256)) * 8)
    one_error(_bench(tmp_path, "--resume"), "rows.jsonl", "not a continuum-nav sweep journal", "UTF-8")
    (tmp_path / "rows.jsonl").write_text("[" * 100_000 + "\n")
    one_error(_bench(tmp_path, "--resume"), "rows.jsonl", "not a continuum-nav sweep journal")


@pytest.mark.parametrize("resume", [False, True])
def test_bench_journal_fifo_is_refused_at_once(tmp_path, resume):
    os.mkfifo(tmp_path / "rows.jsonl")
    one_error(_bench(tmp_path, *(["--resume"] if resume else [])), "rows.jsonl", "regular file")


# ------------------------------------------------------------------------------ scenario texts


#: (file name, text, what the error line must contain)
BAD_SCENARIOS = [
    ("type.toml", f'dt = "a"\n{GOAL}', ("dt:", "expected a number")),
    ("negint.toml", f"[robot]\nsegments = -1\n{GOAL}", ("robot.segments:", "non-negative integer")),
    ("fraction.toml", f"seed = 1.5\n{GOAL}", ("seed:", "non-negative integer")),
    ("bool.toml", f"[robot]\nsegments = true\n{GOAL}", ("robot.segments:", "non-negative integer")),
    ("boolnum.toml", f"stop_at_goal = 1\n{GOAL}", ("stop_at_goal:", "boolean")),
    ("list.toml", "[[goals]]\nposition = [0.0, 0.1]\n", ("goals[0].position:", "list of 3 numbers")),
    ("listtype.toml", "[[goals]]\nposition = 0.1\n", ("goals[0].position:", "list")),
    ("robot-limit.toml", f"[robot]\ntendon_max = 1.0\n{GOAL}", ("robot.tendon_max:", "at most length")),
    ("segment-limit.toml", f"[robot]\ntendon_max = 0.01\n[[robot.segment]]\n[[robot.segment]]\ntendon_max = 1.0\n{GOAL}",
     ("robot.segment[1].tendon_max:", "at most length")),
    ("tiny.toml", f"[robot]\nlength = 5e-324\n{GOAL}", ("robot.length:",)),
    ("gate.toml", f"[estimator]\noutlier_gate = 1e300\n{GOAL}", ("estimator.outlier_gate:", "at most 1e6")),
    ("surrogate.json", '{"name": "\\ud800", "goals": [{"position": [0.05, 0.0, 0.25]}]}', ("name:", "valid Unicode")),
    ("segments-json.json", '{"robot": {"segments": true}, "goals": [{"position": [0.05, 0.0, 0.25]}]}', ("robot.segments:", "integer")),
]


@pytest.mark.parametrize("name,text,needles", BAD_SCENARIOS, ids=[b[0] for b in BAD_SCENARIOS])
@pytest.mark.parametrize("command", ["validate", "run"])
def test_bad_scenario_text_is_named_in_its_own_words(tmp_path, command, name, text, needles):
    path = tmp_path / name
    path.write_text(text)
    one_error(cli(command, str(path)), f"{path}: ", *needles)


def test_python_api_says_scenario_for_lone_surrogates():
    for text in ['{"name": "\\ud800", "goals": [{"position": [0.05, 0.0, 0.25]}]}', 'name = "\\ud800"\n' + GOAL]:
        with pytest.raises(ValueError, match=r"^scenario: name: expected text of valid Unicode"):
            cn.Scenario.from_file(text)
    with pytest.raises(ValueError, match=r"^scenario: name: expected text of valid Unicode"):
        cn.Scenario.from_dict({"name": "\ud800", "goals": [{"position": [0.05, 0.0, 0.25]}]})


def test_plain_data_booleans_are_never_numbers():
    for d, key in [({"stop_at_goal": 1}, "stop_at_goal"), ({"stop_at_goal": 0.0}, "stop_at_goal"),
                   ({"robot": {"segments": True}}, "robot.segments"), ({"dt": False}, "dt")]:
        with pytest.raises(ValueError, match=rf"^scenario: {re.escape(key)}: expected a (boolean|number)"):
            cn.Scenario.from_dict({"goals": [{"position": [0.05, 0.0, 0.25]}], **d})


# ------------------------------------------------------------------------------ warnings


IN_BODY = f"name = \"in-body\"\nduration = 0.05\n{GOAL}[[obstacles]]\ncenter = [0.0, 0.0, 0.15]\nradius = 0.035\n"


def test_run_prints_validates_warnings(tmp_path):
    path = tmp_path / "in-body.toml"
    path.write_text(IN_BODY)
    val = cli("validate", str(path))
    assert val.returncode == 0
    warnings = [ln for ln in val.stderr.splitlines() if ln.startswith("continuum-nav: warning: ")]
    assert warnings and all("obstacles[0]" in w for w in warnings), val.stderr
    run = cli("run", str(path), "--no-mcap", "--out", str(tmp_path / "out"))
    assert run.returncode == 0, run.stderr
    assert [ln for ln in run.stderr.splitlines() if ln.startswith("continuum-nav: warning: ")] == warnings
    quiet = cli("run", str(path), "--no-mcap", "--quiet", "--out", str(tmp_path / "out2"))
    assert quiet.returncode == 0 and "warning" not in quiet.stderr


def test_validate_strict_fails_on_warnings_only(tmp_path):
    path = tmp_path / "in-body.toml"
    path.write_text(IN_BODY)
    out = cli("validate", "--strict", str(path))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("continuum-nav: error: ")]
    assert len(errors) == 1 and "--strict" in errors[0] and str(path) in errors[0], out.stderr
    assert "warning: " in out.stderr  # the warnings themselves say what to change
    ok = tmp_path / "ok.toml"
    ok.write_text(f"duration = 0.05\n{GOAL}")
    out = cli("validate", "--strict", str(ok))
    assert out.returncode == 0 and out.stderr == "", out.stderr


def test_scenario_json_in_errors_is_plain(tmp_path):
    """A scenario dict written as JSON by json.dumps (what benches export) still validates."""
    path = tmp_path / "ok.json"
    path.write_text(json.dumps({"duration": 0.05, "goals": [{"position": [0.05, 0.0, 0.25]}]}))
    assert cli("validate", str(path)).returncode == 0


# ------------------------------------------------------------------------------ documented bounds


#: Number keys whose documented bound is not the general 1e6 (docs/scenario-format.md).
OWN_BOUNDS = {"plant.youngs_modulus": 1e12}


def _number_keys(d: dict, path: tuple = ()) -> list[tuple]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _number_keys(v, path + (k,))
        elif isinstance(v, float):
            out.append(path + (k,))
    return out


def test_every_number_key_enforces_its_documented_bound():
    """docs/scenario-format.md: every gain, speed, distance, time and noise scale is at most 1e6
    (coordinates within +-1e6), unless the key's row says otherwise: each number key of a scenario
    with every table filled in is refused just above its bound, by an error naming the key."""
    base = cn.Scenario.from_dict({"goals": [{"position": [0.05, 0.0, 0.25]}],
                                  "obstacles": [{"center": [0.1, 0.0, 0.1], "radius": 0.01}]}).to_dict()
    keys = _number_keys(base)
    assert len(keys) > 40 and ("estimator", "outlier_gate") in keys
    for path in keys:
        name = ".".join(path)
        bad = json.loads(json.dumps(base))
        node = bad
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = 10 * OWN_BOUNDS.get(name, 1e6)
        with pytest.raises(ValueError, match=rf"^scenario: {re.escape(name)}"):
            cn.Scenario.from_dict(bad)
