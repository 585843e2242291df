"""The documentation site builds without a warning (mkdocs build --strict) and holds the pages a
new user looks for, generated from the code where they can be (CLI help, API, scenario format)."""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _text(path: Path) -> str:
    """A page's text without tags (code highlighting splits commands into spans)."""
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", "", path.read_text())))


def test_site_builds_strict_with_every_page(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "WARNING" not in res.stderr, res.stderr
    pages = {p: _text(site / p / "index.html") for p in
             ["design", "scenario-format", "cli", "python-api", "rust-api", "ros", "benchmark", "tutorial"]}
    assert "Getting started" in (site / "index.html").read_text()
    assert "Tendons and configuration" in pages["design"]  # docs/design.md itself
    assert "barrier_margin" in pages["scenario-format"]
    # the CLI page is the real --help of every command, bench's export option included
    for text in ("continuum-nav validate", "--set KEY=VALUE", "--export DIR", "continuum-nav ros navigator"):
        assert text in pages["cli"], text
    # mkdocstrings rendered the API from the package (docstrings of Python and of the Rust extension)
    for name in ("simulate", "MultistageEKF", "Scenario", "apply_overrides", "scenario_warnings"):
        assert name in pages["python-api"], name
    # the core classes are not bare headings: their docstrings (from the stub) and the records show
    for text in ("A multi-segment tendon-driven continuum robot", "The multistage extended Kalman filter",
                 "The reactive navigator", "Number of segments N", "time_to_goal", "Literal['navigate', 'hold', 'retreat']"):
        assert text in pages["python-api"], text
    assert "cargo doc -p continuum-nav-core -p continuum-nav-sim" in pages["rust-api"]
    assert (site / "tutorial.ipynb").is_file()
