"""Generated blocks in the docs pages: the one writer every table script uses, and where each
block lives (:data:`PAGES`, read by the scripts that write the blocks and the tests that check them).

A block is the text between a begin and an end marker (HTML comments, invisible on the rendered
page), written as ``begin + "\\n" + body + end`` with ``body`` ending in a newline, so that
rewriting a block with the body it holds leaves the file byte-identical. Each marker must occur
exactly once; a file without them is an error, or, with ``append=True``, gets the block at its end
(a docs page the script creates).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["PAGES", "BlockError", "page_paths", "publish", "read_block", "replace_block", "write_block"]

#: The pages that hold each generated block (paths relative to the repository root), by the name
#: in its markers (``<!-- bench-table:begin -->``, ``<!-- fault-table -->``, ...). The README holds
#: one, its headline counts, copied from the others (benches/readme_summary.py).
PAGES: dict[str, tuple[str, ...]] = {
    "chapter-table": ("docs/reproduction.md",),
    "bench-table": ("docs/benchmark.md",),
    "hard-table": ("docs/benchmark.md",),
    "cloud-table": ("docs/point-clouds.md",),
    "camera-table": ("docs/point-clouds.md",),
    "camera-map-table": ("docs/point-clouds.md",),
    "fault-table": ("docs/faults.md",),
    "fuzz-table": ("docs/bad-input.md",),
    "estimator-table": ("docs/estimation.md",),
    "safety-table": ("docs/safety.md",),
    "retreat-table": ("docs/safety.md",),
    "oracle-table": ("docs/benchmark.md",),
    "independent-table": ("docs/benchmark.md",),
    "rod-table": ("docs/physics.md",),
    "readme-summary": ("README.md",),
}


def page_paths(name: str, root: str | Path) -> list[Path]:
    """The files under the repository ``root`` that hold the block ``name`` (a key of :data:`PAGES`).

    Raises:
        KeyError: an unknown block name.
    """
    return [Path(root) / rel for rel in PAGES[name]]


class BlockError(ValueError):
    """The markers of a block are missing, repeated or out of order (the message names the file)."""


def _span(text: str, begin: str, end: str, where: str) -> tuple[int, int] | None:
    """(start of begin, end of end marker), None when neither occurs."""
    nb, ne = text.count(begin), text.count(end)
    if nb == 0 and ne == 0:
        return None
    if nb != 1 or ne != 1:
        raise BlockError(f"{where}: expected the markers {begin} and {end} once each, found {nb} and {ne}")
    a, b = text.index(begin), text.index(end)
    if b < a:
        raise BlockError(f"{where}: the marker {end} comes before {begin}")
    return a, b + len(end)


def read_block(text: str, begin: str, end: str, *, where: str = "text") -> str:
    """The body of the block (between ``begin + "\\n"`` and ``end``).

    Raises:
        BlockError: the markers are missing, repeated or out of order.
    """
    span = _span(text, begin, end, where)
    if span is None:
        raise BlockError(f"{where}: markers {begin} ... {end} not found")
    inner = text[span[0] + len(begin) : span[1] - len(end)]
    return inner.removeprefix("\n")


def replace_block(text: str, body: str, begin: str, end: str, *, where: str = "text", append: bool = False) -> str:
    """``text`` with the block between ``begin`` and ``end`` holding ``body``.

    Args:
        text: the file's text.
        body: the new content; a missing final newline is added (the end marker starts a line).
        begin, end: the markers.
        where: the file's name, for the error message.
        append: add the block at the end of ``text`` when it has neither marker.

    Raises:
        BlockError: the markers are missing (without ``append``), repeated or out of order.
    """
    if not body.endswith("\n"):
        body += "\n"
    block = f"{begin}\n{body}{end}"
    span = _span(text, begin, end, where)
    if span is None:
        if not append:
            raise BlockError(f"{where}: markers {begin} ... {end} not found")
        return text.rstrip("\n") + "\n\n" + block + "\n"
    return text[: span[0]] + block + text[span[1] :]


def write_block(path: str | Path, body: str, begin: str, end: str, *, append: bool = False) -> Path:
    """Rewrites the block of the file ``path`` (see :func:`replace_block`) and returns the path.

    Raises:
        BlockError: the markers are missing (without ``append``), repeated or out of order.
        OSError: the file cannot be read or written.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    new = replace_block(text, body, begin, end, where=str(path), append=append)
    if new != text:
        path.write_text(new, encoding="utf-8")
    return path


def publish(name: str, body: str, begin: str, end: str, root: str | Path, *, dry: bool = False) -> None:
    """What a table script does with its block: prints ``body``, then (unless ``dry``) writes it
    into every page that holds block ``name`` (:data:`PAGES`) under ``root``, naming each on stderr."""
    import sys

    print(body)
    if dry:
        return
    for path in page_paths(name, root):
        write_block(path, body, begin, end)
        print(f"wrote {Path(path).relative_to(root)}", file=sys.stderr)
