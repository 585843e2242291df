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
             ["design", "scenario-format", "cli", "python-api", "rust-api", "ros", "benchmark", "tutorial", "reproduction",
              "navigator", "safety", "faults", "physics", "view", "outputs", "scenarios", "bad-input", "point-clouds"]}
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
    # the reference moved out of the README: each topic has its page, with its generated table
    assert "paper-fig11-10" in pages["reproduction"] and "Lemma 3" in pages["reproduction"]
    assert "worst penetration [mm]" in pages["benchmark"] and "Your robot, your scenarios" in pages["benchmark"]
    for text in ("--robot FILE", "--cases DIR", "--size WxH", "--dpi D"):
        assert text in pages["cli"], text
    assert "null space" in pages["navigator"] and "tendon-length controller" in pages["physics"]
    assert "Update rate" in pages["view"] and "trajectory.parquet" in pages["outputs"]
    assert "[navigator]" in pages["scenarios"] and "total" in pages["bad-input"]
    assert "tendon_rates" in pages["ros"] and "Wiring a real robot" in pages["ros"]


def test_readme_is_a_front_page_that_points_into_the_docs():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    quick = text[text.index("## Quick start") :].split("```bash\n", 1)[1].split("```", 1)[0]
    assert len(quick.strip().splitlines()) == 2
    links = re.findall(r"\]\((docs/[^)#]+)", text)
    assert len(set(links)) >= 15
    for link in links:
        assert (ROOT / link).is_file(), link
    nav = (ROOT / "mkdocs.yml").read_text()
    for link in {link for link in links if link.endswith(".md")}:
        assert link.removeprefix("docs/") in nav, f"{link} is not in the site's navigation"
