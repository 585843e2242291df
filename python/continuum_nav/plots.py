"""Static figures of a run (after the chapter's Figs 11.7-11.11), drawn with matplotlib (Agg).

Every function takes a :class:`continuum_nav.Result`, returns the :class:`matplotlib.figure.Figure`
it drew and, when ``path`` is given, saves it there (PNG, or whatever the suffix names). Figures
are created as plain :class:`~matplotlib.figure.Figure` objects on an Agg canvas, outside pyplot's
figure registry, so they never open a window, never need ``plt.close`` and are garbage-collected
with the last reference.

The kinematics (backbone curves) come from the robot object of the result's scenario
(``result.robot.backbone``, one call for all instants); nothing here computes the robot model.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .figure_text import fit_titles
from .scene import (
    POINTS_PER_SEGMENT,
    backbones,
    goal_tolerance,
    segment_colors,
    segment_slices,
    sphere_extent_points,
    sphere_mesh,
)

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = [
    "snapshot_events",
    "snapshot_figure",
    "clearance_figure",
    "estimation_figure",
    "segment_colors",
    "new_figure",
    "POINTS_PER_SEGMENT",
]


_TRUE_RED = "#d62728"
_EST_BLUE = "#1f77b4"
#: The goal marker: a gold star edged in black, a colour no segment palette uses at this shape.
_GOAL_STYLE: dict[str, Any] = {"marker": "*", "color": "#ffbf00", "markeredgecolor": "k", "markeredgewidth": 0.8}
_TIP_PATH_STYLE: dict[str, Any] = {"color": "#7f3f98", "lw": 1.0, "ls": (0, (4, 1.5))}
#: One colour per tendon j of a segment (the same j in every segment), colour-blind safe.
TENDON_COLORS: tuple[str, str, str] = ("#0072b2", "#e69f00", "#009e73")


def tendon_label(j: int) -> str:
    """The legend name of tendon ``j`` of a segment: its index (``q[3i+j]``, joint ``seg{i}_tendon{j}``)
    and its angle ``2 pi j / 3`` from the segment frame's x axis (docs/design.md)."""
    return f"tendon {j} ({120 * j} deg)"


# --------------------------------------------------------------------------------------------
# shared helpers (also used by animation.py)
# --------------------------------------------------------------------------------------------


def new_figure(figsize: tuple[float, float], dpi: float = 100, layout: Literal["constrained", "compressed", "tight"] | None = None) -> Figure:
    """A Figure attached to an Agg canvas (no pyplot, no GUI); ``layout`` as matplotlib's (e.g.
    "constrained")."""
    fig = Figure(figsize=figsize, dpi=dpi, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def set_equal_3d(ax: Any, center: np.ndarray, half: float) -> None:
    """Equal aspect on a 3D axes: the same range [m] on x, y and z, cubic box."""
    c = np.asarray(center, dtype=np.float64)
    set_box_3d(ax, c - half, c + half)


def scene_box(points: np.ndarray, margin: float = 0.06, min_ratio: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (3,), (3,) [m] of an axis-aligned box around all finite ``points``
    (..., 3): the data range plus ``margin`` of the largest range on every side; an axis narrower
    than ``min_ratio`` of the largest range is widened about its centre to that, so that a flat
    scene still gets a readable axis."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    if p.size == 0:
        return np.full(3, -0.1), np.full(3, 0.1)
    lo, hi = p.min(axis=0), p.max(axis=0)
    big = max(float(np.max(hi - lo)), 2e-3)
    half = np.maximum(0.5 * (hi - lo), 0.5 * min_ratio * big) + margin * big
    mid = 0.5 * (lo + hi)
    return mid - half, mid + half


def set_box_3d(ax: Any, lo: np.ndarray, hi: np.ndarray, zoom: float = 0.92, nticks: int = 4) -> None:
    """Equal scale on a 3D axes with limits ``lo``..``hi`` [m] per axis: the box is shaped like the
    data (``set_box_aspect(hi - lo)``), not a cube, so a tall thin scene fills the axes. The axes
    background is transparent, so that a neighbour's labels are never hidden under it."""
    from matplotlib.ticker import FixedLocator, MaxNLocator

    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    for setter, a, b in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo, hi):
        setter(a, b)
    ax.set_box_aspect(tuple((hi - lo).tolist()), zoom=zoom)
    span = hi - lo
    for j, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        # fewer ticks on a short axis; the x labels end and the y labels start at the same box
        # corner (default view), so ticks within 15 % of that corner are left out
        nbins = max(2, int(round(nticks * span[j] / max(float(span.max()), 1e-12))))
        ticks = MaxNLocator(nbins).tick_values(lo[j], hi[j])
        keep = (ticks >= lo[j] - 1e-12) & (ticks <= hi[j] + 1e-12)
        if j == 0:
            keep &= ticks <= hi[j] - 0.15 * span[j]
        elif j == 1:
            keep &= ticks >= lo[j] + 0.15 * span[j]
        axis.set_major_locator(FixedLocator(ticks[keep]))
    ax.patch.set_alpha(0.0)
    ax.set_xlabel("x [m]", labelpad=2)
    ax.set_ylabel("y [m]", labelpad=2)
    ax.set_zlabel("z [m]", labelpad=2)


def not_ready_spans(t: np.ndarray, ready: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals [s] during which ``ready`` is False, as (start, end) pairs."""
    t = np.asarray(t, dtype=np.float64)
    r = np.asarray(ready, dtype=bool)
    if t.size == 0:
        return []
    flag = np.concatenate([[False], ~r, [False]]).astype(np.int8)
    d = np.diff(flag)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    # a span ends where the next tick (ready) begins, or at the last tick
    t_end = np.append(t[1:], t[-1])
    return [(float(t[s]), float(t_end[e - 1])) for s, e in zip(starts, ends)]



def run_title(result: AnyResult) -> str:
    sc = getattr(result, "scenario", None)
    name = getattr(sc, "name", "") if sc is not None else ""
    return f"{name or 'run'} ({getattr(result, 'method', '?')}, seed {getattr(result, 'seed', 0)})"


def _save(fig: Figure, path: str | Path | None) -> None:
    """Fits the titles into the figure (:func:`continuum_nav.figure_text.fit_titles`), then saves
    it when ``path`` is given."""
    fit_titles(fig)
    if path is not None:
        fig.savefig(Path(path), dpi=fig.dpi, bbox_inches="tight")


def _nearest_ticks(t: np.ndarray, times: Sequence[float]) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)
    want = np.asarray(times, dtype=np.float64)
    if len(t) == 1:
        return np.zeros(len(want), dtype=int)
    i = np.clip(np.searchsorted(t, want), 1, max(len(t) - 1, 1))
    left = t[i - 1]
    right = t[i]
    return np.where(np.abs(want - left) <= np.abs(right - want), i - 1, i).astype(int)


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


def draw_scene(
    ax: Any,
    result: AnyResult,
    k: int,
    bt: np.ndarray,
    be: np.ndarray,
    colors: Sequence[Any],
    pps: int = POINTS_PER_SEGMENT,
) -> None:
    """Draw tick ``k`` on a 3D axes: true backbone per segment (solid), estimated backbone of the
    segments in the estimate (dashed), spheres (black wireframe), goal (gold star), tip path so
    far (purple, dashed).

    Args:
        bt, be: (N*pps+1, 3) true / estimated backbone points at tick k [m].
    """
    n = len(colors)
    for i, sl in enumerate(segment_slices(n, pps)):
        ax.plot(*bt[sl].T, color=colors[i], lw=3.0, solid_capstyle="round")
    n_est = int(np.asarray(result.active_segments)[k])
    if n_est > 0:
        pe = be[: n_est * pps + 1]
        ax.plot(*pe.T, color="k", lw=1.2, ls="--")
    spheres = np.asarray(result.spheres, dtype=np.float64)[k].reshape(-1, 4)
    for c in spheres:
        if np.all(np.isfinite(c)) and c[3] > 0:
            ax.plot_wireframe(*sphere_mesh(c[:3], c[3]), color="k", lw=0.35, alpha=0.8)
    tip = np.asarray(result.tips_true, dtype=np.float64)[: k + 1, -1]
    ax.plot(*tip.T, **_TIP_PATH_STYLE)
    g = np.asarray(result.goals, dtype=np.float64)[k]
    ax.plot([g[0]], [g[1]], [g[2]], ls="", ms=12, zorder=10, **_GOAL_STYLE)


def scene_legend_handles(colors: Sequence[Any]) -> list[Any]:
    """Legend proxies for :func:`draw_scene`: one distinct style per element (segment lines,
    dashed estimate, dashed purple tip path, hollow circle for an obstacle, star for the goal)."""
    n = len(colors)
    handles = [Line2D([], [], color=c, lw=3, label=f"segment {i + 1} (true)") for i, c in enumerate(colors)]
    if n > 6:
        handles = [handles[0], handles[-1]]
    handles += [
        Line2D([], [], color="k", lw=1.2, ls="--", label="estimated backbone"),
        Line2D([], [], label="tip path", **_TIP_PATH_STYLE),
        Line2D([], [], marker="o", ls="", ms=10, markerfacecolor="none", markeredgecolor="k",
               markeredgewidth=0.8, label="obstacle"),
        Line2D([], [], ls="", ms=12, label="goal", **_GOAL_STYLE),
    ]
    return handles


def snapshot_events(result: AnyResult, max_instants: int = 6, min_instants: int = 4) -> list[tuple[int, str]]:
    """The instants worth a snapshot, as (tick, label) pairs in time order.

    Events, most important first: the start, the end, the closest approach (minimum clearance),
    every goal switch (a jump of the goal by more than the goal tolerance), the goal reached
    (``metrics["time_to_goal"]``). Events closer than 1.5 % of the run merge (labels joined);
    at most ``max_instants`` are kept by importance; fewer than ``min_instants`` are topped up
    with the middles of the longest gaps (label "").
    """
    t = np.asarray(result.t, dtype=np.float64)
    T = len(t)
    if T == 0:
        return []
    events: list[tuple[int, str]] = [(0, "start"), (T - 1, "end")]
    clr = np.asarray(result.clearance, dtype=np.float64).reshape(T)
    finite = np.isfinite(clr)
    if finite.any():
        kmin = int(np.argmin(np.where(finite, clr, np.inf)))
        events.append((kmin, f"closest approach ({clr[kmin] * 1e3:.1f} mm)"))
    goals = np.asarray(result.goals, dtype=np.float64).reshape(T, 3)
    if T > 1:
        jumps = np.flatnonzero(np.linalg.norm(np.diff(goals, axis=0), axis=1) > goal_tolerance(result)) + 1
        events += [(int(k), "goal switch") for k in jumps]
    ttg = (getattr(result, "metrics", None) or {}).get("time_to_goal")
    if ttg is not None and np.isfinite(ttg):
        events.append((int(_nearest_ticks(t, [float(ttg)])[0]), "goal reached"))

    gap = 0.015 * (t[-1] - t[0])
    kept: list[list[Any]] = []  # [tick, labels]
    for k, label in events:
        near = next((e for e in kept if abs(t[e[0]] - t[k]) <= gap), None)
        if near is not None:
            if label not in near[1]:
                near[1].append(label)
        elif len(kept) < max_instants:
            kept.append([k, [label]])
    while len(kept) < min(min_instants, max_instants, T):
        ticks = sorted(e[0] for e in kept)
        i = int(np.argmax(np.diff(t[ticks])))
        mid = int(_nearest_ticks(t, [0.5 * (t[ticks[i]] + t[ticks[i + 1]])])[0])
        if mid in ticks:
            break
        kept.append([mid, [""]])
    return [(int(k), ", ".join(x for x in labels if x)) for k, labels in sorted(kept, key=lambda e: e[0])]


def snapshot_figure(
    result: AnyResult, times: Sequence[float] | None = None, path: str | Path | None = None
) -> Figure:
    """Robot, obstacles and goal at a few instants (Figs 11.8-11.11 of the chapter).

    Args:
        result: the run.
        times: instants [s] to draw (each is snapped to the nearest tick); default the events of
            :func:`snapshot_events` (start, closest approach, goal switches, goal reached, end;
            4 to 6 instants), each titled with its event. Up to 4 panels use 2 columns, more 3.
        path: where to save the figure (PNG), or None.

    Returns:
        The Figure: one 3D axes per instant, equal scale, shared limits fitted to the scene.
    """
    t = np.asarray(result.t, dtype=np.float64)
    if times is None:
        chosen = snapshot_events(result)
        idx = np.array([k for k, _ in chosen], dtype=int)
        labels = [label for _, label in chosen]
    else:
        idx = _nearest_ticks(t, list(times))
        labels = [""] * len(idx)
    n = int(np.asarray(result.tips_true).shape[1])
    colors = segment_colors(n)
    bt, be = backbones(result, idx)
    pts = [bt.reshape(-1, 3), np.asarray(result.tips_true)[:, -1], np.asarray(result.goals),
           sphere_extent_points(np.asarray(result.spheres)[idx]), np.zeros((1, 3))]
    lo, hi = scene_box(np.concatenate(pts))

    m = len(idx)
    cols = 1 if m == 1 else (2 if m <= 4 else 3)
    rows = max(1, int(np.ceil(m / cols)))
    # a tall, thin scene gets narrower columns (less white between the panels)
    width = 4.6 * float(np.clip(max(hi[0] - lo[0], hi[1] - lo[1]) / (hi[2] - lo[2]), 0.7, 1.0))
    fig = new_figure((width * cols, (min(4.6, 1.05 * width) + 0.5) * rows + 0.7))
    for j, k in enumerate(idx):
        ax = fig.add_subplot(rows, cols, j + 1, projection="3d")
        draw_scene(ax, result, int(k), bt[j], be[j], colors)
        set_box_3d(ax, lo, hi)
        ax.set_title(f"t = {t[k]:.2f} s" + (f"\n{labels[j]}" if labels[j] else ""), fontsize=10)
        ax.tick_params(labelsize=7, pad=1)
    fig.suptitle(run_title(result))
    handles = scene_legend_handles(colors)
    if m < rows * cols:  # a free grid cell holds the legend
        ax = fig.add_subplot(rows, cols, rows * cols)
        ax.axis("off")
        ax.legend(handles=handles, loc="center", fontsize=9, frameon=False)
        bottom = 0.03
    else:
        fig.legend(handles=handles, loc="lower center", ncol=min(4, len(handles)), fontsize=8, frameon=False)
        bottom = 0.09
    fig.subplots_adjust(left=0.02, right=0.95, bottom=bottom, top=0.9, wspace=0.12, hspace=0.08)
    _save(fig, path)
    return fig


def _shade_not_ready(ax: Any, result: AnyResult, label: bool) -> None:
    for j, (a, b) in enumerate(not_ready_spans(result.t, result.ready)):
        ax.axvspan(a, b, color="0.85", zorder=0, label="estimator not ready" if (label and j == 0) else None)


def clearance_figure(result: AnyResult, path: str | Path | None = None) -> Figure:
    """Clearance and tip error over time (2 rows, shared time axis).

    Top: clearance [mm] (body to nearest obstacle surface minus body radius, true state) with the
    collision line at 0. Bottom: tip error [mm] (log scale) with the goal tolerance. Grey spans:
    the estimator had not converged (navigation inactive).
    """
    t = np.asarray(result.t, dtype=np.float64)
    clr = np.asarray(result.clearance, dtype=np.float64)
    err = np.asarray(result.tip_error, dtype=np.float64)
    fig = new_figure((8.0, 6.0), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)

    _shade_not_ready(ax1, result, label=True)
    finite = np.isfinite(clr)
    if finite.any():
        ax1.plot(t, np.where(finite, clr, np.nan) * 1e3, color=_EST_BLUE, lw=1.2, label="clearance")
        kmin = int(np.nanargmin(np.where(finite, clr, np.nan)))
        ax1.plot([t[kmin]], [clr[kmin] * 1e3], "v", color="k", ms=5,
                 label=f"min {clr[kmin] * 1e3:.2f} mm")
    else:
        ax1.text(0.5, 0.5, "no obstacles", transform=ax1.transAxes, ha="center", va="center", color="0.4")
    ax1.axhline(0.0, color=_TRUE_RED, lw=1.0, ls="--", label="collision")
    ax1.set_ylabel("clearance [mm]")
    ax1.legend(loc="best", fontsize=8)
    ax1.grid(alpha=0.3)

    _shade_not_ready(ax2, result, label=True)
    tol = goal_tolerance(result)
    pos = err[np.isfinite(err) & (err > 0)]
    ax2.plot(t, err * 1e3, color="k", lw=1.2, label="tip error")
    ax2.axhline(tol * 1e3, color="#2ca02c", lw=1.0, ls="--", label=f"goal tolerance {tol * 1e3:g} mm")
    ttg = (getattr(result, "metrics", None) or {}).get("time_to_goal")
    if ttg is not None and np.isfinite(ttg):
        ax2.axvline(float(ttg), color="#2ca02c", lw=0.8, ls=":", label=f"reached at {float(ttg):.2f} s")
    if pos.size and pos.max() / max(pos.min(), 1e-12) > 20:
        ax2.set_yscale("log")
    ax2.set_ylabel("tip error [mm]")
    ax2.set_xlabel("time [s]")
    ax2.legend(loc="best", fontsize=8)
    ax2.grid(alpha=0.3, which="both")
    if len(t):
        ax2.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1e-3)
    fig.suptitle(run_title(result))
    _save(fig, path)
    return fig


def estimation_figure(result: AnyResult, path: str | Path | None = None) -> Figure:
    """Estimation quality (Fig 11.7 of the chapter).

    (a) top row, one axes per segment: the 3 tendon deviations [mm] over time, true red solid,
    estimated blue dashed (shown from the tick the segment joins the estimate; the join is
    marked by a dotted line).
    (b) bottom row: the end effector's measured tip (red dots; missing readings absent) vs its
    estimate (blue) and truth (thin black), per axis [mm]; and all segment tips in 3D.
    """
    t = np.asarray(result.t, dtype=np.float64)
    T = len(t)
    q_true = np.asarray(result.q_true, dtype=np.float64).reshape(T, -1)
    q_est = np.asarray(result.q_est, dtype=np.float64).reshape(T, -1)
    n = q_true.shape[1] // 3
    active = np.asarray(result.active_segments).reshape(T)
    meas = np.asarray(result.measurements, dtype=np.float64).reshape(T, n, 3)
    tips_est = np.asarray(result.tips_est, dtype=np.float64).reshape(T, n, 3)
    tips_true = np.asarray(result.tips_true, dtype=np.float64).reshape(T, n, 3)

    fig = new_figure((max(12.0, 3.6 * n), 8.4), layout="constrained")
    subfigs: Any = fig.subfigures(2, 1, height_ratios=[1.0, 1.1])
    top, bottom = subfigs[0], subfigs[1]
    top.suptitle("(a) tendon states: true (solid) vs estimated (dashed), one colour per tendon", fontsize=10)
    axs = np.atleast_1d(top.subplots(1, n, sharey=True))
    for i, ax in enumerate(axs):
        joined = active > i
        est = np.where(joined[:, None], q_est[:, 3 * i: 3 * i + 3], np.nan)
        for j in range(3):
            name = tendon_label(j)
            ax.plot(t, q_true[:, 3 * i + j] * 1e3, color=TENDON_COLORS[j], lw=1.1, label=f"{name}, true")
            ax.plot(t, est[:, j] * 1e3, color=TENDON_COLORS[j], lw=1.1, ls="--", label=f"{name}, estimated")
        if joined.any() and not joined[0]:
            ax.axvline(t[int(np.argmax(joined))], color="0.4", lw=0.8, ls=":")
        ax.set_title(f"segment {i + 1}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("tendon deviation [mm]")
    # one legend for the row: the tendons by colour, true and estimated by line style
    top.legend(handles=[*(Line2D([], [], color=TENDON_COLORS[j], lw=2.0, label=tendon_label(j)) for j in range(3)),
                        Line2D([], [], color="0.2", label="true"),
                        Line2D([], [], color="0.2", ls="--", label="estimated"),
                        Line2D([], [], color="0.4", ls=":", label="segment joins the estimate")],
               loc="outside lower center", ncol=6, fontsize=8, frameon=False)

    bottom.suptitle("(b) end-effector position: measured (red) vs estimated (blue)", fontsize=10)
    gs = bottom.add_gridspec(1, 4, width_ratios=[1, 1, 1, 1.4], wspace=0.45)
    for c, name in enumerate("xyz"):
        ax = bottom.add_subplot(gs[0, c])
        _shade_not_ready(ax, result, label=c == 0)
        ax.plot(t, meas[:, -1, c] * 1e3, ".", color=_TRUE_RED, ms=2.0, label="measured")
        ax.plot(t, tips_est[:, -1, c] * 1e3, color=_EST_BLUE, lw=0.9, label="estimated")
        ax.plot(t, tips_true[:, -1, c] * 1e3, color="k", lw=0.7, label="true", zorder=5)
        ax.set_ylabel(f"{name} [mm]")
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
        if c == 0:
            ax.legend(fontsize=7, loc="best")
    ax3 = bottom.add_subplot(gs[0, 3], projection="3d")
    colors = segment_colors(n)
    for i in range(n):
        m = meas[:, i]
        ax3.plot(*m.T, ".", color=_TRUE_RED, ms=1.2)
        ax3.plot(*tips_est[:, i].T, color=_EST_BLUE, lw=1.0, ls="--")
        ax3.plot(*tips_true[-1:, i].T, "o", color=colors[i], ms=4)
    lo, hi = scene_box(np.concatenate([meas.reshape(-1, 3), tips_est.reshape(-1, 3), np.zeros((1, 3))]))
    set_box_3d(ax3, lo, hi, zoom=0.9, nticks=3)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.label.set_size(8)
    ax3.set_title("all segment tips", fontsize=9)
    ax3.tick_params(labelsize=7, pad=0)
    fig.suptitle(run_title(result))
    _save(fig, path)
    return fig

