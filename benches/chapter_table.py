"""Regenerates the README's chapter table: every navigation scenario of the chapter with no
avoidance beside each method as published and with this project's additions, and the
plain-vs-multistage EKF comparison (:mod:`continuum_nav.chapter` holds the definitions).

    python benches/chapter_table.py              # writes docs/chapter/chapter.{json,md} and the README block
    python benches/chapter_table.py --no-readme  # only the docs/chapter files

The README block lies between ``<!-- chapter-table:begin -->`` and ``<!-- chapter-table:end -->``;
tests/test_chapter.py checks that it equals :func:`continuum_nav.chapter.markdown` of the
committed JSON and that a fresh run gives that JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from continuum_nav import chapter
from continuum_nav.bench.blocks import write_block

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- chapter-table:begin -->", "<!-- chapter-table:end -->"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "chapter")
    ap.add_argument("--no-readme", dest="readme", action="store_false", help="leave README.md alone")
    a = ap.parse_args(argv)
    data = chapter.collect()
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "chapter.json").write_text(json.dumps({"script": "benches/chapter_table.py", **data}, indent=1) + "\n")
    block = chapter.markdown(data)
    (a.out / "chapter.md").write_text("# The chapter's experiments (benches/chapter_table.py)\n\n" + block)
    if a.readme:
        write_block(ROOT / "README.md", block, BEGIN, END)
    print(block)


if __name__ == "__main__":
    main()
