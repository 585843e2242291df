"""The table scripts share one block writer (continuum_nav.bench.blocks) and run their cases on the
benchmark's runner (continuum_nav.bench.table_runs: process pool, retries, journal)."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest
from continuum_nav.bench import generate
from continuum_nav.bench.blocks import (
    BlockError,
    read_block,
    replace_block,
    write_block,
)
from continuum_nav.bench.faults import generate_faults
from continuum_nav.bench.journal import read_journal
from continuum_nav.bench.runner import without_timing
from continuum_nav.bench.table_runs import journal_path, run_variant
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
#: Every script that writes a block into README.md or the docs.
SCRIPTS = ["benches/bench_tables.py", "benches/chapter_table.py", "benches/camera_table.py", "benches/fault_table.py", "benches/estimator_table.py",
           "benches/bench_cloud.py", "scripts/fuzz.py", "benches/safety_table.py", "benches/retreat_capacity.py", "benches/oracle_table.py",
           "benches/rod_table.py", "benches/camera_map_table.py", "benches/readme_summary.py"]


# ---------------------------------------------------------------------------------- the writer


def test_replace_block_swaps_only_the_body():
    text = "head\n<!-- t -->\nold\n<!-- /t -->\ntail\n"
    assert replace_block(text, "new\n", "<!-- t -->", "<!-- /t -->") == "head\n<!-- t -->\nnew\n<!-- /t -->\ntail\n"
    assert replace_block(text, "new", "<!-- t -->", "<!-- /t -->") == "head\n<!-- t -->\nnew\n<!-- /t -->\ntail\n"
    assert read_block(text, "<!-- t -->", "<!-- /t -->") == "old\n"
    assert replace_block(text, read_block(text, "<!-- t -->", "<!-- /t -->"), "<!-- t -->", "<!-- /t -->") == text


def test_bad_markers_are_one_line_errors_naming_the_file(tmp_path):
    p = tmp_path / "index.md"  # a docs page's name
    p.write_text("no block here\n")
    with pytest.raises(BlockError, match=r"index\.md: markers <!-- t --> \.\.\. <!-- /t --> not found"):
        write_block(p, "x\n", "<!-- t -->", "<!-- /t -->")
    assert p.read_text() == "no block here\n"
    write_block(p, "x\n", "<!-- t -->", "<!-- /t -->", append=True)
    assert p.read_text() == "no block here\n\n<!-- t -->\nx\n<!-- /t -->\n"
    p.write_text("<!-- t -->\na\n<!-- /t -->\n<!-- t -->\nb\n<!-- /t -->\n")
    with pytest.raises(BlockError, match="once each, found 2 and 2"):
        write_block(p, "x\n", "<!-- t -->", "<!-- /t -->", append=True)
    with pytest.raises(BlockError, match="comes before"):
        replace_block("<!-- /t -->\n<!-- t -->\n", "x", "<!-- t -->", "<!-- /t -->")


@pytest.mark.parametrize("rel", SCRIPTS)
def test_every_table_script_writes_through_the_shared_writer(rel):
    tree = ast.parse((ROOT / rel).read_text())
    names = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "continuum_nav.bench.blocks" for a in n.names}
    assert names & {"write_block", "publish"}, f"{rel}: does not import continuum_nav.bench.blocks.write_block or publish"
    own = [n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "replace_block"]
    assert not own, f"{rel}: keeps its own block replacement"
    markers = {"BEGIN", "END", "begin", "end"}
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr in ("index", "find", "sub")
             and any(isinstance(x, ast.Name) and x.id in markers for a in n.args for x in ast.walk(a))]
    assert not calls, f"{rel}: cuts the text at its markers itself"


def _markers():
    out = []
    for rel in SCRIPTS:
        mod = load_script(rel)
        pairs = [tuple(v[3]) for v in mod.SUITES.values()] if hasattr(mod, "SUITES") else [(mod.BEGIN, mod.END)]
        out += [(rel, b, e) for b, e in pairs]
    return out


@pytest.mark.parametrize(("rel", "begin", "end"), _markers())
def test_rewriting_the_committed_blocks_leaves_the_files_byte_identical(rel, begin, end, tmp_path):
    """What each script's block looks like on disk is what the shared writer writes."""
    found = 0
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = page.read_text()
        if begin not in text:
            continue
        found += 1
        copy = tmp_path / page.name
        copy.write_bytes(page.read_bytes())
        write_block(copy, read_block(text, begin, end, where=str(page)), begin, end)
        assert copy.read_bytes() == page.read_bytes(), f"{page.name}: {begin}"
    assert found >= 1, f"{rel}: no committed block {begin}"


# ------------------------------------------------------------------------- the shared runner


def test_fault_table_rows_on_the_pool_equal_the_in_process_rows(tmp_path):
    ft = load_script("benches/fault_table.py")
    cases = generate_faults(2, 0, fault="none") + generate_faults(2, 0, fault="latency-5")
    local = sorted((ft.run_one(c) for c in cases), key=lambda r: r["case"])
    pooled = ft.run_all(cases, workers=2, journal_dir=tmp_path)
    strip = ("attempts",)
    assert [{k: v for k, v in r.items() if k not in strip} for r in pooled] == local
    assert ft.table(pooled, ["none", "latency-5"], 2) == ft.table(local, ["none", "latency-5"], 2)
    head, rows, bad = read_journal(journal_path(tmp_path, "faults"))
    assert bad == 0 and head["runs"] == 4 and sorted(r["case"] for r in rows) == [r["case"] for r in local]
    # a resumed run reads every row back from the journal and runs nothing
    again = ft.run_all(cases, workers=2, journal_dir=tmp_path, resume=True)
    assert ft.table(again, ["none", "latency-5"], 2) == ft.table(local, ["none", "latency-5"], 2)
    assert len(read_journal(journal_path(tmp_path, "faults"))[1]) == 4


def test_camera_table_rows_on_the_pool_equal_the_in_process_rows():
    ct = load_script("benches/camera_table.py")
    cases = generate("depth-camera", 1, 0)
    local = [ct.run_one((c, s, m)) for _l, s, m in ct.VARIANTS for c in cases]
    pooled = ct.run_all(cases, workers=2)
    assert pooled == local
    assert ct.block(pooled, 1, 0, 2, 1.0) == ct.block(local, 1, 0, 2, 1.0)


def test_a_journal_of_other_cases_is_refused(tmp_path):
    cases = generate("trap", 1, 0, duration=0.5)
    rows, _ = run_variant("v", cases, ["none"], journal_dir=tmp_path)
    assert len(rows) == 1 and rows[0]["error"] is None
    other = generate("trap", 1, 1, duration=0.5)
    with pytest.raises(ValueError, match="another sweep"):
        run_variant("v", other, ["none"], journal_dir=tmp_path, resume=True)
    kept, _ = run_variant("v", cases, ["none"], journal_dir=tmp_path, resume=True)
    assert without_timing(kept) == without_timing(rows)
    assert json.loads(journal_path(tmp_path, "v").read_text().splitlines()[0])["sweep"]["table"] == "v"
