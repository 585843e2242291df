"""benches/estimator_table.py: the committed README and docs blocks are the script's rendering of
its committed JSON, and a fresh run of the first trials of every cell gives the committed rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from continuum_nav.bench.blocks import read_block
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


et = load_script("benches/estimator_table.py")
DATA = json.loads(et.JSON.read_text())


@pytest.mark.parametrize("page", [et.PAGE])
def test_committed_blocks_are_the_rendering_of_the_committed_record(page):
    assert read_block(page.read_text(), et.BEGIN, et.END, where=str(page)) == et.markdown(DATA)


def test_a_fresh_run_gives_the_committed_rows():
    first = 6
    for cell in DATA["cells"]:
        plain = dict(et.ESTIMATORS)[cell["estimator"]]
        gate = dict(et.GATES)[cell["gate"]]
        fresh = et.run_cell(cell["motion"], plain, gate, DATA["poses"], DATA["seeds"], first=first)
        for key, rows in fresh.items():
            assert rows == cell[key][:first], (cell["motion"], cell["estimator"], cell["gate"], key)


def test_the_record_covers_every_variant_at_the_issue_size():
    cells = {(c["motion"], c["estimator"], c["gate"]) for c in DATA["cells"]}
    assert cells == {(m[0], e[0], g[0]) for m in et.MOTIONS for e in et.ESTIMATORS for g in et.GATES}
    assert DATA["poses"] * DATA["seeds"] >= 500
    assert all(len(c["tip_error_um"]) == DATA["poses"] * DATA["seeds"] for c in DATA["cells"])


def test_the_sentences_follow_the_numbers():
    data = json.loads(json.dumps(DATA))
    # Make a gate-off cell fail: the claim that the failures are the gate's must go.
    cell = next(c for c in data["cells"] if c["gate"] == "gate off")
    cell["tip_error_um"] = [10_000] + cell["tip_error_um"][1:]
    assert "The failures are the gate's" in " ".join(et.findings(DATA))
    assert "The failures are the gate's" not in " ".join(et.findings(data))
    s = et.summary(cell)
    assert s["failed"] >= 1 and s["n"] == len(cell["tip_error_um"])


def test_bad_counts_are_one_line_errors(capsys):
    with pytest.raises(SystemExit):
        et.main(["--poses", "0"])
    assert "--poses: expected a positive count, got 0" in capsys.readouterr().err
