"""Fuzz tests: every public entry point, fed hostile arguments by hypothesis, ends in a
ValueError/TypeError with a one-line message or returns finite numbers; mutated scenario files
fail with an error naming a key path or run to finite output. The generators are those of
scripts/fuzz.py (the >= 1e6-call standalone run whose totals the README shows); hypothesis drives
them through its ``randoms()`` so that failures shrink and replay."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import continuum_nav as cn
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
fuzz = load_script("scripts/fuzz.py")
mut = fuzz.mutations  # scripts/fuzz_mutations.py

EXAMPLES = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None)


@pytest.mark.parametrize("name", fuzz.NAMES)
def test_entry_point_fails_cleanly_or_returns_finite(name):
    fn = fuzz.ENTRY_POINTS[name]

    @EXAMPLES
    @given(st.randoms(use_true_random=False))
    def check(rng):
        with np.errstate(all="ignore"):
            outcome, detail = fuzz.outcome(fn, rng)
        assert outcome in fuzz.FINE, f"{name}: {outcome}: {detail}"

    check()


def test_outcome_classifies_what_it_must_reject():
    """The checker itself: a NaN out, another exception or a multi-line message is not fine."""
    assert fuzz.outcome(lambda rng: np.array([0.0, np.nan]), None)[0] == "non-finite-output"
    assert fuzz.outcome(lambda rng: {"u": [1.0, np.inf]}, None)[0] == "non-finite-output"
    assert fuzz.outcome(lambda rng: 1 / 0, None)[0] == "other-exception"
    assert fuzz.outcome(lambda rng: (_ for _ in ()).throw(ValueError("a\nb")), None)[0] == "other-exception"
    assert fuzz.outcome(lambda rng: (_ for _ in ()).throw(ValueError("")), None)[0] == "other-exception"
    assert fuzz.outcome(lambda rng: (_ for _ in ()).throw(TypeError("x: expected")), None)[0] == "TypeError"
    assert fuzz.outcome(lambda rng: np.zeros(3), None)[0] == "ok-finite"


def _check_scenario(make):
    try:
        sc = make()
    except (ValueError, TypeError) as e:
        assert mut.names_key_path(str(e)), f"no key path in: {e}"
        assert "\n" not in str(e), str(e)
        return "rejected"
    res = mut.run_scenario(sc)  # a scenario that passed validation must run
    assert fuzz.finite(res), "non-finite output of a validated scenario"
    return "ran"


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None)
@given(st.randoms(use_true_random=False), st.sampled_from(["dict", "json", "toml"]), st.integers(1, 4))
def test_mutated_scenario_files_name_the_key_or_run(rng, form, n):
    mut._load_builtin()
    name = rng.choice(sorted(mut._BUILTIN))
    if form == "toml":
        text = re.sub(r"(?m)^duration\s*=.*$", f"duration = {mut.SHORT}", mut._BUILTIN_TEXT[name])
        _check_scenario(lambda: cn.Scenario.from_toml(mut.mutate_toml(rng, text, n)))
    else:
        d = mut.mutate(rng, mut.shortened(mut._BUILTIN[name]), n)
        _check_scenario(lambda: cn.Scenario.from_dict(d) if form == "dict" else cn.Scenario.from_json(json.dumps(d)))


def test_mutations_both_reject_and_run():
    """The mutation fuzz exercises both branches (it would prove nothing if all were rejected)."""
    import random

    mut._load_builtin()
    seen = set()
    for i in range(60):
        rng = random.Random(i)
        d = mut.mutate(rng, mut.shortened(mut._BUILTIN[rng.choice(sorted(mut._BUILTIN))]), 1)
        seen.add(_check_scenario(lambda: cn.Scenario.from_dict(d)))
    assert seen == {"rejected", "ran"}


def test_workers_count_crashes_and_hangs():
    """scripts/fuzz.py isolates calls in workers: an abort and a hang are counted, the run goes
    on, and the exit status is non-zero."""
    env = dict(os.environ, FUZZ_SELF_TEST="1")
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "fuzz.py"), "--calls", "12", "--workers", "2", "--hang-s", "2"],
                       capture_output=True, text=True, timeout=120, env=env)
    assert p.returncode == 1, p.stdout + p.stderr
    total = re.search(r"^\| \*\*total\*\* \| (.*) \|$", p.stdout, re.M).group(1)
    counts = dict(zip(fuzz.OUTCOMES + ["calls"], (int(v.strip("* ")) for v in total.split("|"))))
    assert counts["calls"] == 12 and counts["crash"] >= 1 and counts["hang"] >= 1 and counts["ok-finite"] >= 1, counts


def test_readme_fuzz_table_is_well_formed():
    from continuum_nav.bench.blocks import PAGES

    text = (ROOT / PAGES["fuzz-table"][0]).read_text()
    assert text.count(fuzz.BEGIN) == 1 and text.count(fuzz.END) == 1
    block = text[text.index(fuzz.BEGIN): text.index(fuzz.END)]
    assert "scripts/fuzz.py --calls" in block and "machine:" in block
    rows = [r for r in block.splitlines() if r.startswith("| ")]
    head = [c.strip() for c in rows[0].strip("|").split("|")]
    assert head == ["entry point"] + fuzz.OUTCOMES + ["calls"]
    body = {}
    for r in rows[1:]:
        cells = [c.strip().strip("*") for c in r.strip("|").split("|")]
        body[cells[0]] = [int(c) for c in cells[1:]]
    total = body.pop("total")
    assert set(body) == set(fuzz.NAMES), "the table lists every entry point of the fuzz script"
    for name, row in body.items():
        assert sum(row[:-1]) == row[-1], name
    assert [sum(col) for col in zip(*body.values())] == total
    assert total[-1] >= 1_000_000
    bad = [o for o in fuzz.OUTCOMES if o not in fuzz.FINE]
    assert all(total[fuzz.OUTCOMES.index(o)] == 0 for o in bad), "the committed run found bugs"
