"""Aggregates benchmark rows per family and method and writes the outputs.

:func:`summarize` gives one record per (family, method) (per (family, method, profile) when the
rows carry a ``profile``) and, when there are several families, one per method over all of them
(family "all"). Rates are percentages of the runs that completed (no error); ``errors`` counts the
others. Counts are exact: ``successes``, ``collisions`` and ``failures`` (completed runs that did
not succeed, plus errors) out of ``n``; ``worst_penetration`` is the deepest collision, -min
clearance [m] (None without one). Percentages are printed with enough decimals that a single
event out of n shows (:func:`format_pct`). Clearances, lengths and path lengths are in m, times in s,
``us_per_tick`` in microseconds per tick.

:func:`write_outputs` writes, into one folder: ``cases.parquet`` (or ``cases.csv`` without
pyarrow), ``summary.md``, ``summary.json``, ``success_collision.png`` and ``clearance.png``.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..figure_text import fit_titles
from .runner import ROW_COLUMNS

# The tables are formatted in tables.py (which knows the summary's columns); the names are re-exported
# here because callers read a summary and its table from one module.
from .tables import (  # noqa: F401
    SUMMARY_COLUMNS,
    findings,
    format_cell,
    format_pct,
    markdown_table,
    readme_block,
    rich_table,
    table_rows,
)

_ROW_TYPES = {
    "family": "string",
    "case": "string",
    "method": "string",
    "seed": "int64",
    "attempts": "int64",
    "success": "bool",
    "reached": "bool",
    "held": "bool",
    "collided": "bool",
    "ticks": "int64",
    "error": "string",
    "profile": "string",
}


def _finite(values: Iterable[Any]) -> np.ndarray:
    a = np.array([float(v) for v in values if v is not None], dtype=float)
    return a[np.isfinite(a)]


def _mean(values: Iterable[Any]) -> float | None:
    a = _finite(values)
    return float(a.mean()) if a.size else None


def _median(values: Iterable[Any]) -> float | None:
    a = _finite(values)
    return float(np.median(a)) if a.size else None


def _pct(values: Iterable[Any], q: float) -> float | None:
    a = _finite(values)
    return float(np.percentile(a, q)) if a.size else None


def _rate(flags: Sequence[Any]) -> float | None:
    return 100.0 * sum(bool(f) for f in flags) / len(flags) if flags else None


def _record(family: str, method: str, rows: Sequence[dict[str, Any]], profile: str | None = None) -> dict[str, Any]:
    ok = [r for r in rows if r.get("error") is None]
    reached = [r for r in ok if r.get("reached")]
    collided = [r for r in ok if r.get("collided")]
    depths = _finite(-r["min_clearance"] for r in collided)
    rec: dict[str, Any] = {"family": family, "method": method}
    if profile is not None:
        rec["profile"] = profile
    return rec | {
        "n": len(rows),
        "errors": len(rows) - len(ok),
        "successes": sum(bool(r["success"]) for r in ok),
        "success_pct": _rate([r["success"] for r in ok]),
        "collisions": len(collided),
        "collision_pct": _rate([r["collided"] for r in ok]),
        "worst_penetration": float(depths.max()) if depths.size else None,
        "failures": len(rows) - sum(bool(r["success"]) for r in ok),
        "reached_pct": _rate([r["reached"] for r in ok]),
        "clearance_p5": _pct([r["min_clearance"] for r in ok], 5),
        "clearance_p50": _pct([r["min_clearance"] for r in ok], 50),
        "time_to_goal_mean": _mean([r["time_to_goal"] for r in reached]),
        "time_to_goal_median": _median([r["time_to_goal"] for r in reached]),
        "path_length_mean": _mean([r["path_length"] for r in ok]),
        "max_length_change_mean": _mean([r["max_length_change"] for r in ok]),
        "us_per_tick_mean": _mean([r["us_per_tick"] for r in ok]),
    }


def _ordered(values: Iterable[str]) -> list[str]:
    seen: dict[str, None] = {}
    for v in values:
        seen.setdefault(v, None)
    return list(seen)


def summarize(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per (family, method) (in first-seen order), or per (family, method, profile) when
    rows carry a ``profile`` key, plus "all" records over the families when there is more than
    one. See :data:`SUMMARY_COLUMNS`."""
    families = _ordered(r["family"] for r in rows)
    profiled = any("profile" in r for r in rows)
    variants: list[tuple[str, str | None]] = list(dict.fromkeys((r["method"], r.get("profile", "-") if profiled else None) for r in rows))
    out = []

    def group(fam: str | None, m: str, p: str | None) -> list[dict[str, Any]]:
        return [r for r in rows if (fam is None or r["family"] == fam) and r["method"] == m and (p is None or r.get("profile", "-") == p)]

    for f in families:
        for m, p in variants:
            g = group(f, m, p)
            if g:
                out.append(_record(f, m, g, p))
    if len(families) > 1:
        for m, p in variants:
            out.append(_record("all", m, group(None, m, p), p))
    return out


def _json_safe(v: Any) -> Any:
    """Plain JSON values: non-finite floats -> None, numpy scalars -> Python."""
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, Path):
        return str(v)
    return v


def _write_cases(rows: Sequence[dict[str, Any]], out: Path) -> Path:
    columns = list(ROW_COLUMNS) + sorted({k for r in rows for k in r} - set(ROW_COLUMNS))
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pa = None
    if pa is not None:
        fields = []
        for c in columns:
            t = _ROW_TYPES.get(c, "float64")
            fields.append(pa.field(c, {"string": pa.string(), "int64": pa.int64(), "bool": pa.bool_()}.get(t, pa.float64())))
        data = {c: [r.get(c) for r in rows] for c in columns}
        table = pa.table(data, schema=pa.schema(fields))
        path = out / "cases.parquet"
        pq.write_table(table, path)
        return path
    path = out / "cases.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in columns})
    return path


def _plot_rates(summary: Sequence[dict[str, Any]], path: Path) -> Path:
    rates_figure(summary).savefig(path, dpi=RATES_DPI)
    return path


#: Pixels per inch of the benchmark figures.
RATES_DPI = 120


def rates_figure(summary: Sequence[dict[str, Any]]) -> Any:
    """The :class:`matplotlib.figure.Figure` of ``success_collision.png``: success and collision rate [%] per family, one bar per method (and profile, when the
    records have several). A bar below 5 % gets its count written above it ("0/200", "1/1112"),
    so a panel of zeros reads as measured zeros, not as missing data ("n/a" marks a missing
    record); the legend sits above the panels, clear of every bar."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    recs = [r for r in summary if r["family"] != "all"]
    families = _ordered(r["family"] for r in recs)
    profiled = len({r.get("profile", "-") for r in recs}) > 1
    variants = _ordered(f"{r['method']} ({r['profile']})" if profiled and r.get("profile", "-") != "-" else r["method"]
                        for r in recs)

    def variant(r: dict[str, Any]) -> str:
        return f"{r['method']} ({r['profile']})" if profiled and r.get("profile", "-") != "-" else r["method"]

    fig = Figure(figsize=(max(7.0, 0.3 * len(families) * len(variants) + 2.5), 6.4), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    width = 0.84 / max(1, len(variants))
    x = np.arange(len(families))
    panels = ((axes[0], "success_pct", "successes", "success [%]"),
              (axes[1], "collision_pct", "collisions", "collision [%]"))
    for ax, key, count, label in panels:
        for j, v in enumerate(variants):
            xs = x + (j - (len(variants) - 1) / 2) * width
            for xi, f in zip(xs, families):
                rec = next((r for r in recs if r["family"] == f and variant(r) == v), None)
                val = rec.get(key) if rec else None
                if rec is None or val is None:
                    ax.text(xi, 1.0, "n/a", rotation=90, ha="center", va="bottom", fontsize=6.5, color="0.4")
                elif val < 5.0:  # a bar too short to see: its count, k/n
                    ax.text(xi, val + 1.0, f"{rec[count]}/{rec['n'] - rec.get('errors', 0)}", rotation=90,
                            ha="center", va="bottom", fontsize=6.5, color=f"C{j}")
            vals = [np.nan] * len(families)
            for i, f in enumerate(families):
                rec = next((r for r in recs if r["family"] == f and variant(r) == v), None)
                if rec and rec.get(key) is not None:
                    vals[i] = rec[key]
            ax.bar(xs, vals, width, label=v, color=f"C{j}")
        ax.set_ylabel(label)
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    axes[0].set_title("success (reached, held, no collision) and collision rate by family; k/n: k of n runs")
    fig.legend(handles, labels, loc="outside upper center", ncol=len(variants) if len(variants) <= 5 else 4,
               fontsize="small", frameon=False)
    axes[1].set_xticks(x)
    axes[1].set_xticklabels(families, rotation=20, ha="right")
    fig.set_dpi(RATES_DPI)  # the titles are fitted at the dpi the file is written with
    return fit_titles(fig)


def _plot_clearance(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ok = [r for r in rows if r.get("error") is None]
    families = _ordered(r["family"] for r in ok) or ["-"]
    methods = _ordered(r["method"] for r in ok) or ["-"]
    fig = Figure(figsize=(max(6.0, 1.4 * len(families) + 2), 4.5), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    width = 0.8 / max(1, len(methods))
    colors = [f"C{j}" for j in range(len(methods))]
    for j, m in enumerate(methods):
        data, pos = [], []
        for i, f in enumerate(families):
            vals = 1000 * _finite(r["min_clearance"] for r in ok if r["family"] == f and r["method"] == m)
            if vals.size:
                data.append(vals)
                pos.append(i + (j - (len(methods) - 1) / 2) * width)
        if data:
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, manage_ticks=False)
            for box in bp["boxes"]:
                box.set_facecolor(colors[j])
                box.set_alpha(0.6)
        ax.plot([], [], color=colors[j], lw=6, alpha=0.6, label=m)
    ax.axhline(0.0, color="k", lw=0.8, ls="--")
    ax.set_xticks(np.arange(len(families)))
    ax.set_xticklabels(families, rotation=20, ha="right")
    ax.set_ylabel("min clearance [mm]")
    ax.set_title("minimum body clearance per case (below 0: collision)")
    ax.legend(title="method", fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    fig.set_dpi(RATES_DPI)
    fit_titles(fig).savefig(path, dpi=RATES_DPI)
    return path


def write_outputs(
    rows: Sequence[dict[str, Any]],
    out_dir: str | Path,
    *,
    throughput: dict[str, Any] | None = None,
    meta: dict[str, Any] | None = None,
    plots: bool = True,
) -> dict[str, Path]:
    """Writes the case table, the summaries and the plots into ``out_dir`` (created).

    Args:
        rows: rows of :func:`continuum_nav.bench.run_cases`.
        out_dir: output folder.
        throughput: e.g. from :func:`continuum_nav.bench.runner.timed_run` (cases_per_s, ...),
            stored in summary.json and shown in summary.md.
        meta: anything else worth recording (families, n, seed, methods, ...).
        plots: write the two PNG plots.

    Returns:
        {"cases": path, "summary_md": path, "summary_json": path, "plot_rates": path,
        "plot_clearance": path} (the plot keys only when ``plots``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(rows)
    paths: dict[str, Path] = {"cases": _write_cases(rows, out)}

    doc = {
        "generated": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "meta": meta or {},
        "throughput": throughput or {},
        "units": {
            "clearance_p5": "m",
            "clearance_p50": "m",
            "time_to_goal_mean": "s",
            "time_to_goal_median": "s",
            "path_length_mean": "m",
            "max_length_change_mean": "m",
            "us_per_tick_mean": "us",
            "worst_penetration": "m",
            "rates": "percent of completed runs",
            "counts": "runs out of n",
        },
        "summary": summary,
        "errors": [{"case": r["case"], "method": r["method"], "error": r["error"]} for r in rows if r.get("error")],
    }
    p = out / "summary.json"
    p.write_text(json.dumps(_json_safe(doc), indent=2) + "\n")
    paths["summary_json"] = p

    lines = ["# continuum-nav benchmark", ""]
    if meta:
        lines.append("  ".join(f"**{k}**: {v}" for k, v in meta.items()) + "\n")
    lines.append(markdown_table(summary))
    lines.append(
        "Counts are runs out of n; rates are percentages of the runs that completed, printed so that one run shows; "
        "success = reached the goal without collision; failures = the other runs (errors included); worst "
        "penetration = the deepest collision (-min clearance). "
        "Clearance p5/p50: percentiles over cases of the minimum body clearance. Times to goal are over "
        "the runs that reached it; max ds is the largest segment length change. us/tick: estimator + navigator.\n"
    )
    if throughput:
        cps = throughput.get("cases_per_s")
        rps = throughput.get("runs_per_s")
        lines.append(
            f"Throughput: {throughput.get('cases')} cases, {throughput.get('runs')} runs in "
            f"{throughput.get('wall_s', float('nan')):.1f} s "
            f"({cps if cps is None else f'{cps:.2f}'} cases/s, {rps if rps is None else f'{rps:.2f}'} runs/s; "
            f"{throughput.get('executor')}"
            + (f", {throughput.get('workers')} workers" if throughput.get("workers") else "")
            + ").\n"
        )
    errs = [e for e in doc["errors"] if isinstance(e, dict)]
    if errs:
        lines.append(f"## Errors ({len(errs)})\n")
        lines += [f"- `{e['case']}` / {e['method']}: {e['error']}" for e in errs[:50]]
        if len(errs) > 50:
            lines.append(f"- ... and {len(errs) - 50} more (see summary.json)")
        lines.append("")
    p = out / "summary.md"
    p.write_text("\n".join(lines))
    paths["summary_md"] = p

    if plots:
        paths["plot_rates"] = _plot_rates(summary, out / "success_collision.png")
        paths["plot_clearance"] = _plot_clearance(rows, out / "clearance.png")
    return paths
