"""Tables of a benchmark summary: markdown (README, summary.md), rich (the CLI) and the findings,
sentences derived from the counts (never typed)."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

#: Keys of a summary record, in table order.
SUMMARY_COLUMNS: tuple[str, ...] = (
    "family",
    "method",
    "n",
    "errors",
    "successes",
    "success_pct",
    "collisions",
    "collision_pct",
    "worst_penetration",
    "failures",
    "reached_pct",
    "clearance_p5",
    "clearance_p50",
    "time_to_goal_mean",
    "time_to_goal_median",
    "path_length_mean",
    "max_length_change_mean",
    "us_per_tick_mean",
)


def columns(summary: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """The table columns of a summary: :data:`SUMMARY_COLUMNS`, with ``profile`` after ``method``
    when the records have one."""
    if any("profile" in r for r in summary):
        return SUMMARY_COLUMNS[:2] + ("profile",) + SUMMARY_COLUMNS[2:]
    return SUMMARY_COLUMNS


_HEADERS = {
    "family": "family",
    "method": "method",
    "profile": "profile",
    "n": "n",
    "errors": "errors",
    "successes": "successes",
    "success_pct": "success %",
    "collisions": "collisions",
    "collision_pct": "collision %",
    "worst_penetration": "worst penetration [mm]",
    "failures": "failures",
    "reached_pct": "reached %",
    "clearance_p5": "clearance p5 [mm]",
    "clearance_p50": "clearance p50 [mm]",
    "time_to_goal_mean": "mean t goal [s]",
    "time_to_goal_median": "median t goal [s]",
    "path_length_mean": "path [mm]",
    "max_length_change_mean": "max ds [mm]",
    "us_per_tick_mean": "us/tick",
}

_MM = {"clearance_p5", "clearance_p50", "path_length_mean", "max_length_change_mean"}

#: Count columns shown as "k/n".
_COUNTS = {"successes", "collisions", "failures"}


def format_pct(value: float, n: int) -> str:
    """A percentage of n runs with enough decimals that one run out of n is not rounded to 0
    (and 0 stays "0"): 0 decimals up to n = 100, 1 up to 1000, 2 up to 10000, ..."""
    decimals = max(0, math.ceil(math.log10(max(n, 1))) - 2) if n > 1 else 0
    return f"{value:.{decimals}f}"


def format_cell(key: str, value: Any, n: int | None = None) -> str:
    """Text of one summary value (lengths shown in mm; counts as "k/n" when n is given;
    percentages with :func:`format_pct` when n is given)."""
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if key in _COUNTS and n is not None:
        return f"{int(value)}/{n}"
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    v = float(value)
    if not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    if key in _MM:
        return f"{1000 * v:.1f}"
    if key == "worst_penetration":
        return f"{1000 * v:.2f}"
    if key.endswith("_pct"):
        return format_pct(v, n) if n is not None else f"{v:.0f}"
    if key == "us_per_tick_mean":
        return f"{v:.1f}"
    return f"{v:.2f}"


def _completed(rec: dict[str, Any]) -> int:
    return int(rec.get("n") or 0) - int(rec.get("errors") or 0)


def table_rows(summary: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """(headers, rows of text) of a summary: counts out of n, percentages of the completed runs."""
    cols = columns(summary)
    headers = [_HEADERS[k] for k in cols]
    body = []
    for rec in summary:
        row = []
        for k in cols:
            if k in _COUNTS:
                row.append(format_cell(k, rec.get(k), int(rec["n"])))
            elif k.endswith("_pct"):
                row.append(format_cell(k, rec.get(k), _completed(rec)))
            else:
                row.append(format_cell(k, rec.get(k)))
        body.append(row)
    return headers, body


def markdown_table(summary: Sequence[dict[str, Any]]) -> str:
    """The summary as a GitHub Markdown table."""
    headers, body = table_rows(summary)
    align = ["---" if k in ("family", "method", "profile") else "--:" for k in columns(summary)]
    lines = ["| " + " | ".join(headers) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"


_RICH_HEADERS = {
    "family": "family",
    "method": "method",
    "profile": "profile",
    "n": "n",
    "errors": "err",
    "successes": "succ",
    "success_pct": "succ\n%",
    "collisions": "coll",
    "collision_pct": "coll\n%",
    "worst_penetration": "worst\npen [mm]",
    "failures": "fail",
    "reached_pct": "reach\n%",
    "clearance_p5": "clr p5\n[mm]",
    "clearance_p50": "clr p50\n[mm]",
    "time_to_goal_mean": "t goal\nmean [s]",
    "time_to_goal_median": "t goal\nmed [s]",
    "path_length_mean": "path\n[mm]",
    "max_length_change_mean": "max ds\n[mm]",
    "us_per_tick_mean": "us/\ntick",
}


#: Columns the terminal table drops first when it does not fit (least important first).
_DROP_ORDER = (
    "time_to_goal_median",
    "success_pct",
    "failures",
    "reached_pct",
    "path_length_mean",
    "errors",
    "clearance_p50",
    "us_per_tick_mean",
    "max_length_change_mean",
)


def rich_table(summary: Sequence[dict[str, Any]], title: str | None = "continuum-nav bench", width: int | None = None):
    """The summary as a compact ``rich.table.Table`` (lengths in mm).

    Args:
        width: the console width [characters]; when the table would be wider, the columns of
            :data:`_DROP_ORDER` are left out, in that order (summary.md always has them all).
    """
    from rich import box
    from rich.table import Table
    from rich.text import Text

    _, body = table_rows(summary)
    all_cols = columns(summary)
    cols = list(all_cols)

    def need(cs: list[str]) -> int:
        total = 0
        for k in cs:
            j = all_cols.index(k)
            w = max([len(x) for x in _RICH_HEADERS[k].split("\n")] + [len(r[j]) for r in body])
            total += w + 3
        return total

    if width is not None:
        for k in _DROP_ORDER:
            if need(cols) <= width:
                break
            cols.remove(k)
    table = Table(title=title, box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, padding=(0, 1))
    for k in cols:
        left = k in ("family", "method", "profile")
        table.add_column(Text(_RICH_HEADERS[k]), justify="left" if left else "right", no_wrap=True)
    for rec, r in zip(summary, body):
        style = "bold" if rec["family"] == "all" else None
        table.add_row(*[Text(r[all_cols.index(k)]) for k in cols], style=style)
    return table


# ------------------------------------------------------------------------------------ README


def _by(summary: Sequence[dict[str, Any]], family: str, method: str, profile: str | None) -> dict[str, Any] | None:
    return next((r for r in summary if r["family"] == family and r["method"] == method and r.get("profile") == profile), None)


def findings(summary: Sequence[dict[str, Any]]) -> list[str]:
    """Sentences derived from a profiled summary (never typed): collisions and successes of every
    method and profile over all families, exact counts out of n, and how they compare."""
    fam = "all" if any(r["family"] == "all" for r in summary) else summary[0]["family"]
    recs = [r for r in summary if r["family"] == fam]
    out = []
    for r in recs:
        who = r["method"] + (f" ({r['profile']})" if r.get("profile") not in (None, "-") else "")
        depth = "" if r["worst_penetration"] is None else f", deepest {1000 * r['worst_penetration']:.2f} mm"
        out.append(
            f"{who}: {r['collisions']}/{r['n']} runs collide ({format_pct(r['collision_pct'] or 0.0, _completed(r))} %{depth}), "
            f"{r['successes']}/{r['n']} succeed, {r['errors']} errors."
        )
    for m in ("electric", "magnetic"):
        pub, proj = _by(recs, fam, m, "published"), _by(recs, fam, m, "project")
        if pub and proj:
            rel = "fewer" if proj["collisions"] < pub["collisions"] else ("as many" if proj["collisions"] == pub["collisions"] else "more")
            than = "as" if rel == "as many" else "than"
            out.append(f"{m}: the project profile collides in {rel} runs {than} the published one ({proj['collisions']} vs {pub['collisions']} of {pub['n']}).")
    for p in ("published", "project"):
        e, mg = _by(recs, fam, "electric", p), _by(recs, fam, "magnetic", p)
        if e and mg:
            rel = "more" if mg["successes"] > e["successes"] else ("as many" if mg["successes"] == e["successes"] else "fewer")
            than = "as" if rel == "as many" else "than"
            out.append(f"{p} profile: magnetic succeeds in {rel} runs {than} electric ({mg['successes']} vs {e['successes']} of {e['n']}).")
    return out


def readme_block(doc: dict[str, Any]) -> str:
    """The README's benchmark block from a summary.json document: the table and the findings."""
    summary = doc["summary"]
    notes = findings(summary)
    rerun = doc.get("meta", {}).get("rerun")
    if rerun:
        # Timings come from two runs under different loads: comparable within a method only.
        notes.append(f"Rerun: {rerun}; the us/tick of the rerun rows was measured in that run, the others' in the earlier one: compare timings within a method.")
    return markdown_table(summary) + "\n" + "\n".join(f"- {s}" for s in notes) + "\n"


# ------------------------------------------------------------------------------------ outputs


