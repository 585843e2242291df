"""The benchmark blocks of docs/benchmark.md are data, not typing: rendered from the committed
docs/bench/summary.json, that summary is the one its cases.parquet gives, committed cases rerun to
the same rows, and a fresh small run of benches/bench_tables.py has the same table format."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pytest

from continuum_nav.bench import generate
from continuum_nav.bench.blocks import PAGES
from continuum_nav.bench.runner import run_case
from continuum_nav.bench.summary import markdown_table, readme_block, summarize

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benches"))
import bench_tables  # noqa: E402

BEGIN, END = "<!-- bench-table:begin -->\n", "<!-- bench-table:end -->"
#: The page that holds the benchmark blocks (the shared writer's map).
(PAGE,) = PAGES["bench-table"]


def _readme_block() -> str:
    text = (ROOT / PAGE).read_text()
    return text[text.index(BEGIN) + len(BEGIN) : text.index(END)]


def _doc() -> dict:
    return json.loads((ROOT / "docs" / "bench" / "summary.json").read_text())


def _committed_rows() -> list[dict]:
    pq = pytest.importorskip("pyarrow.parquet")
    return pq.read_table(ROOT / "docs" / "bench" / "cases.parquet").to_pylist()


def test_readme_block_is_rendered_from_the_committed_summary():
    doc = _doc()
    assert doc["meta"]["script"] == "benches/bench_tables.py --suite chapter"
    assert _readme_block() == readme_block(doc)


def test_hard_block_is_rendered_from_its_summary_and_the_default_navigator_meets_its_numbers():
    doc = json.loads((ROOT / "docs" / "bench-hard" / "summary.json").read_text())
    assert doc["meta"]["script"] == "benches/bench_tables.py --suite hard"
    text = (ROOT / PAGES["hard-table"][0]).read_text()
    begin, end = "<!-- hard-table:begin -->\n", "<!-- hard-table:end -->"
    assert text[text.index(begin) + len(begin) : text.index(end)] == readme_block(doc)
    guarded = [r for r in doc["summary"] if r["method"] == "guarded"]
    families = {r["family"] for r in guarded} - {"all"}
    assert len(families) >= 8 and sum(r["n"] for r in guarded if r["family"] != "all") >= 10_000
    for r in guarded:
        assert r["collisions"] == 0 and r["errors"] == 0, r
        assert r["successes"] >= 0.98 * r["n"], r


def test_committed_summary_is_the_summary_of_its_cases():
    rows = _committed_rows()
    fresh = summarize(rows)
    committed = _doc()["summary"]
    assert len(fresh) == len(committed)
    for a, b in zip(fresh, committed):
        for k in ("family", "method", "profile", "n", "errors", "successes", "collisions", "failures"):
            assert a[k] == b[k], (a["family"], a["method"], a.get("profile"), k)
        if a["worst_penetration"] is None:
            assert b["worst_penetration"] is None
        else:
            assert math.isclose(a["worst_penetration"], b["worst_penetration"], rel_tol=1e-12)


@pytest.mark.parametrize("family", ["trap", "head-on"])
def test_committed_cases_rerun_to_the_same_rows(family):
    rows = _committed_rows()
    case = generate(family, 1, 0)[0]
    for label, overrides, methods in bench_tables.VARIANTS:
        c = {**case, "navigator": {**case.get("navigator", {}), **overrides}}
        for m in methods:
            got = run_case(c, m)
            (want,) = [r for r in rows if r["case"] == case["name"] and r["method"] == m and r["profile"] == label]
            for k in ("collided", "reached", "success", "ticks"):
                assert got[k] == want[k], (label, m, k)
            assert math.isclose(got["min_clearance"], want["min_clearance"], rel_tol=1e-12, abs_tol=1e-15)


def _cell_kind(cell: str) -> str:
    cell = cell.strip()
    for kind, pat in (("count", r"\d+/\d+"), ("num", r"-?\d+(\.\d+)?"), ("none", r"-"), ("inf", r"-?inf")):
        if re.fullmatch(pat, cell):
            return kind
    return "text"


def test_committed_table_has_the_format_of_a_fresh_small_run():
    rows, _ = bench_tables.run(1, 1, families=("trap",), progress=False)
    fresh = markdown_table(summarize(rows)).splitlines()
    committed = [line for line in _readme_block().splitlines() if line.startswith("|")]
    assert fresh[:2] == committed[:2]  # header and alignment
    variants = lambda lines: [tuple(c.strip() for c in line.split("|")[2:4]) for line in lines[2:]]  # noqa: E731
    assert variants(fresh) == [v for v, line in zip(variants(committed), committed[2:]) if "| trap |" in line]
    for line in committed[2:]:
        cells = line.split("|")[1:-1]
        assert len(cells) == len(fresh[0].split("|")[1:-1])
        kinds = [_cell_kind(c) for c in cells]
        # counts out of n where the header says so, never a bare rate
        for header, kind in zip(fresh[0].split("|")[1:-1], kinds):
            if header.strip() in ("successes", "collisions", "failures"):
                assert kind == "count", line


def _without_generated_blocks(text: str) -> str:
    """``text`` without the bodies of its generated blocks (either marker style, any name)."""
    text = re.sub(r"<!-- ([\w-]+):begin -->.*?<!-- \1:end -->", "", text, flags=re.S)
    return re.sub(r"<!-- ([\w-]+-table) -->.*?<!-- /\1 -->", "", text, flags=re.S)


def test_no_typed_collision_claims_outside_the_generated_blocks():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    assert len(pages) > 10
    for page in pages:
        text = _without_generated_blocks(page.read_text())
        m = re.search(r"no collisions? in|collision-free in \d|\d+ ?% (success|collision)", text, re.I)
        assert m is None, f"{page.relative_to(ROOT)}: typed claim {m.group(0)!r}"
    # the filter removes what it should: a claim inside a block is allowed, outside it is not
    sample = "a <!-- x:begin -->\n12 % success\n<!-- x:end --> b <!-- y-table -->\n3 % collision\n<!-- /y-table -->"
    assert _without_generated_blocks(sample) == "a  b "


def test_the_readme_holds_only_its_summary_and_every_block_lives_where_the_writer_says():
    """The README's one block is the summary copied from the docs' blocks
    (benches/readme_summary.py); every table lives in the docs, where PAGES says."""
    readme = (ROOT / "README.md").read_text()
    assert re.findall(r"<!-- ([\w-]+):begin -->", readme) == ["readme-summary"] and not re.search(r"<!-- [\w-]+-table -->", readme)
    assert PAGES["readme-summary"] == ("README.md",)
    for name, pages in PAGES.items():
        if name == "readme-summary":
            continue
        marker = f"<!-- {name}:begin -->" if name in ("chapter-table", "bench-table", "hard-table", "estimator-table") else f"<!-- {name} -->"
        holders = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").rglob("*.md") if marker in p.read_text())
        assert holders == sorted(pages), (name, holders)


def test_rerun_replaces_one_methods_rows_and_keeps_the_others(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "hard"
    bench_tables.main(["--suite", "hard", "--n", "1", "--workers", "1", "--out", str(out), "--no-page"])
    before = pq.read_table(out / "cases.parquet").to_pylist()
    # A row of another method altered on disk must come back as it is (it is kept, not rerun).
    rows = [dict(r, final_tip_error=-1.0) if r["method"] == "electric" else r for r in before]
    pq.write_table(pq.read_table(out / "cases.parquet").from_pylist(rows), out / "cases.parquet")
    bench_tables.main(["--suite", "hard", "--n", "1", "--workers", "1", "--out", str(out), "--no-page", "--rerun", "guarded"])
    after = pq.read_table(out / "cases.parquet").to_pylist()
    key = lambda r: (r["case"], r["method"], r["profile"])  # noqa: E731
    assert sorted(map(key, after)) == sorted(map(key, before))
    assert all(r["final_tip_error"] == -1.0 for r in after if r["method"] == "electric")
    guarded = {r["case"]: r for r in before if r["method"] == "guarded"}
    assert all(r["success"] == guarded[r["case"]]["success"] and r["final_tip_error"] >= 0 for r in after if r["method"] == "guarded")
    doc = json.loads((out / "summary.json").read_text())
    assert doc["meta"]["rerun"].startswith("guarded") and doc["throughput"]["runs"] == len(guarded)
    # The variants in the order of a whole run, and the block says which rows were rerun.
    assert [key(r)[1:] for r in after] == [key(r)[1:] for r in before]
    assert "Rerun: guarded" in bench_tables.readme_block(doc)
    with pytest.raises(SystemExit, match="n = 1, this one 2"):
        bench_tables.main(["--suite", "hard", "--n", "2", "--workers", "1", "--out", str(out), "--no-page", "--rerun", "guarded"])
    with pytest.raises(SystemExit):
        bench_tables.main(["--suite", "hard", "--n", "1", "--out", str(out), "--no-page", "--rerun", "nosuch"])
