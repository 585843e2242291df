"""Regenerates the chapter table of docs/reproduction.md: every navigation scenario of the chapter with no
avoidance beside each method as published and with this project's additions, and the
plain-vs-multistage EKF comparison (:mod:`continuum_nav.chapter` holds the definitions).

    python benches/chapter_table.py              # writes docs/chapter/chapter.{json,md} and the page's block
    python benches/chapter_table.py --no-page    # only the docs/chapter files

The block (docs/reproduction.md, :data:`continuum_nav.bench.blocks.PAGES`) lies between ``<!-- chapter-table:begin -->`` and ``<!-- chapter-table:end -->``;
tests/test_chapter.py checks that it equals :func:`continuum_nav.chapter.markdown` of the
committed JSON and that a fresh run gives that JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from continuum_nav import chapter
from continuum_nav.bench.blocks import page_paths, write_block

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- chapter-table:begin -->", "<!-- chapter-table:end -->"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "chapter")
    ap.add_argument("--no-page", "--no-readme", dest="page", action="store_false", help="leave docs/reproduction.md alone")
    a = ap.parse_args(argv)
    data = chapter.collect()
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "chapter.json").write_text(json.dumps({"script": "benches/chapter_table.py", **data}, indent=1) + "\n")
    block = chapter.markdown(data)
    (a.out / "chapter.md").write_text("# The chapter's experiments (benches/chapter_table.py)\n\n" + block)
    if a.page:
        for path in page_paths("chapter-table", ROOT):
            write_block(path, block, BEGIN, END)
    print(block)


if __name__ == "__main__":
    main()
