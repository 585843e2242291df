"""mkdocs hooks of the documentation site (mkdocs.yml ``hooks:``).

The command-line page is written at build time from the CLI itself: the marker
``<!-- cli-reference -->`` in docs/cli.md becomes the ``--help`` text of ``continuum-nav`` and of
every command and subcommand, exactly as a user sees it, so the page cannot drift from the code.
"""

from __future__ import annotations

from typing import Any

MARKER = "<!-- cli-reference -->"


def _commands(group: Any, path: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Every command path below ``group`` (a click group), depth first, in registration order."""
    out: list[tuple[str, ...]] = []
    for name, cmd in getattr(group, "commands", {}).items():
        if getattr(cmd, "hidden", False):
            continue
        out.append(path + (name,))
        out += _commands(cmd, path + (name,))
    return out


def cli_reference() -> str:
    """Markdown: one section per command with its help text."""
    import typer
    from typer.testing import CliRunner

    from continuum_nav.cli import app

    runner = CliRunner()
    root = typer.main.get_command(app)
    parts = []
    for path in [()] + _commands(root):
        res = runner.invoke(app, [*path, "--help"], env={"COLUMNS": "100", "TERM": "dumb"}, prog_name="continuum-nav")
        if res.exit_code != 0:
            raise RuntimeError(f"continuum-nav {' '.join(path)} --help failed: {res.output}")
        title = "continuum-nav " + " ".join(path) if path else "continuum-nav"
        parts.append(f"## `{title.strip()}`\n\n```text\n{res.stdout.rstrip()}\n```\n")
    return "\n".join(parts)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    if MARKER in markdown:
        return markdown.replace(MARKER, cli_reference())
    return markdown
