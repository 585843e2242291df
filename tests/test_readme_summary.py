"""benches/readme_summary.py: the README's "Measured" block is the rendering of the generated
blocks in the docs as they are committed (so a regenerated table without a rerun of the summary
fails here), and its reading of a table takes exactly one row."""

from __future__ import annotations

import pytest
from continuum_nav.bench.blocks import read_block

from _scripts import ROOT, load_script

rs = load_script("benches/readme_summary.py")


def test_the_committed_summary_is_the_rendering_of_the_committed_tables():
    committed = read_block((ROOT / "README.md").read_text(), rs.BEGIN, rs.END, where="README.md")
    assert committed == rs.summary(ROOT)


def test_tables_are_read_by_header_and_a_row_must_be_unique():
    text = "x\n\n| a | b |\n|---|--:|\n| **all** | `1/2` |\n| c | 3/4 |\n\nafter\n| q |\n|---|\n| 5 |\n"
    t = rs.tables(text)
    assert t == [[{"a": "all", "b": "1/2"}, {"a": "c", "b": "3/4"}], [{"q": "5"}]]
    assert rs.row(t[0], "t", a="c") == {"a": "c", "b": "3/4"}
    with pytest.raises(KeyError, match="expected one row"):
        rs.row(t[0] + t[0], "t", a="c")


def test_every_count_in_the_summary_is_k_over_n():
    import re

    body = rs.summary(ROOT)
    # no percentages: counts are k/n
    assert "%" not in body
    assert len(re.findall(r"\b\d+/\d+\b", body)) >= 30
