"""CI runs exactly the README's Quick start test line, and that line needs nothing else: the
``[test]`` extra pulls every extra the tests exercise, and the lint gates are configured."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CI = ROOT / ".ci" / "run"


def _quick_start_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Quick start\n", 1)[1].split("\n## ", 1)[0]
    block = section.split("```bash\n", 1)[1].split("```", 1)[0]
    return [ln for ln in block.splitlines() if ln.strip()]


def test_ci_runs_exactly_the_readme_test_line():
    lines = _quick_start_lines()
    assert len(lines) == 2, lines
    out = subprocess.run(["bash", str(CI), "--print-test-line"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    assert out.stdout == lines[1] + "\n"
    assert '".[test]"' in lines[1] and "cargo test" in lines[1] and "pytest -q tests" in lines[1]
    script = CI.read_text()
    # the line is run as written in the README (checked against it first), and nothing is
    # pip-installed before it (the [test] extra must suffice)
    run = "\n" + lines[1] + "\n"
    assert run in script and f"ci_line='{lines[1]}'" in script
    before = script.split(run, 1)[0]
    assert "pip install" not in before.replace(f"ci_line='{lines[1]}'", "")


def test_ci_runs_the_house_rule_gates_after_the_tests():
    after = CI.read_text().split("\n" + _quick_start_lines()[1] + "\n", 1)[1]
    for gate in ("cargo fmt --all -- --check", "cargo clippy --workspace --all-targets -- -D warnings",
                 "ruff check python tests benches scripts"):
        assert gate in after, gate


def _pyproject() -> dict:
    tomllib = pytest.importorskip("tomllib")
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_test_extra_pulls_every_extra_the_tests_need():
    extras = _pyproject()["project"]["optional-dependencies"]
    test = extras["test"]
    pulled: set[str] = set()
    for req in test:
        m = re.fullmatch(r"continuum-nav\[([^\]]+)\]", req.replace(" ", ""))
        if m:
            pulled |= set(m.group(1).split(","))
    # tests/test_ros.py, test_physics.py, test_view.py, test_outputs.py (MP4), test_bench.py (dask), test_docs.py,
    # test_oracle.py (OMPL)
    for extra in ("ros", "physics", "view", "video", "cluster", "docs", "planning"):
        assert extra in pulled and extra in extras, extra
    assert any(r.startswith("ruff") for r in test)


def test_ruff_is_configured_for_the_code():
    lint = _pyproject()["tool"]["ruff"]
    assert lint["line-length"] == 160 and {"E", "F", "W"} <= set(lint["lint"]["select"])
