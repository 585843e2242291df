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
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .scene import (
    POINTS_PER_SEGMENT,
    backbones,
    goal_tolerance,
    scene_limits,
    segment_colors,
    segment_slices,
    sphere_extent_points,
    sphere_mesh,
)

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = [
    "snapshot_figure",
    "clearance_figure",
    "estimation_figure",
    "segment_colors",
    "new_figure",
    "POINTS_PER_SEGMENT",
]


_TRUE_RED = "#d62728"
_EST_BLUE = "#1f77b4"


# --------------------------------------------------------------------------------------------
# shared helpers (also used by animation.py)
# --------------------------------------------------------------------------------------------


def new_figure(figsize: tuple[float, float], dpi: float = 100) -> Figure:
    """A Figure attached to an Agg canvas (no pyplot, no GUI)."""
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig








def set_equal_3d(ax: Any, center: np.ndarray, half: float) -> None:
    """Equal aspect on a 3D axes: the same range [m] on x, y and z, cubic box."""
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), center):
        setter(c - half, c + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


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
    segments in the estimate (dashed), spheres (black wireframe), goal (red dot), tip path so far.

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
    ax.plot(*tip.T, color="0.45", lw=0.9)
    g = np.asarray(result.goals, dtype=np.float64)[k]
    ax.scatter([g[0]], [g[1]], [g[2]], color=_TRUE_RED, s=30, depthshade=False)


def scene_legend_handles(colors: Sequence[Any]) -> list[Any]:
    """Legend proxies for :func:`draw_scene`."""
    n = len(colors)
    handles = [Line2D([], [], color=c, lw=3, label=f"segment {i + 1} (true)") for i, c in enumerate(colors)]
    if n > 6:
        handles = [handles[0], handles[-1]]
    handles += [
        Line2D([], [], color="k", lw=1.2, ls="--", label="estimated backbone"),
        Line2D([], [], color="0.45", lw=0.9, label="tip path"),
        Line2D([], [], color="k", lw=0.5, label="obstacle"),
        Line2D([], [], color=_TRUE_RED, marker="o", ls="", label="goal"),
    ]
    return handles


def snapshot_figure(
    result: AnyResult, times: Sequence[float] | None = None, path: str | Path | None = None
) -> Figure:
    """Robot, obstacles and goal at a few instants (Figs 11.8-11.11 of the chapter).

    Args:
        result: the run.
        times: instants [s] to draw (each is snapped to the nearest tick); default 4 instants
            evenly spread from the first to the last tick. Four give the chapter's 2x2 grid;
            other counts use 2 columns.
        path: where to save the figure (PNG), or None.

    Returns:
        The Figure: one 3D axes per instant, equal aspect, shared limits.
    """
    t = np.asarray(result.t, dtype=np.float64)
    want = list(np.linspace(t[0], t[-1], 4)) if times is None else list(times)
    idx = _nearest_ticks(t, want)
    n = int(np.asarray(result.tips_true).shape[1])
    colors = segment_colors(n)
    bt, be = backbones(result, idx)
    pts = [bt.reshape(-1, 3), np.asarray(result.tips_true)[:, -1], np.asarray(result.goals),
           sphere_extent_points(np.asarray(result.spheres)[idx]), np.zeros((1, 3))]
    center, half = scene_limits(np.concatenate(pts))

    m = len(idx)
    cols = 1 if m == 1 else 2
    rows = max(1, int(np.ceil(m / cols)))
    fig = new_figure((5.0 * cols, 4.6 * rows + 0.6))
    for j, k in enumerate(idx):
        ax = fig.add_subplot(rows, cols, j + 1, projection="3d")
        draw_scene(ax, result, int(k), bt[j], be[j], colors)
        set_equal_3d(ax, center, half)
        ax.set_title(f"t = {t[k]:.2f} s", fontsize=10)
        ax.tick_params(labelsize=7)
    fig.suptitle(run_title(result))
    fig.legend(handles=scene_legend_handles(colors), loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.subplots_adjust(bottom=0.08, top=0.92, wspace=0.05, hspace=0.12)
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
    fig = new_figure((8.0, 6.0))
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

    fig = new_figure((max(12.0, 3.6 * n), 8.0))
    subfigs: Any = fig.subfigures(2, 1, height_ratios=[1.0, 1.1])
    top, bottom = subfigs[0], subfigs[1]
    top.suptitle("(a) tendon states: true (red, solid) vs estimated (blue, dashed)", fontsize=10)
    axs = np.atleast_1d(top.subplots(1, n, sharey=True))
    for i, ax in enumerate(axs):
        joined = active > i
        est = np.where(joined[:, None], q_est[:, 3 * i: 3 * i + 3], np.nan)
        for j in range(3):
            ax.plot(t, q_true[:, 3 * i + j] * 1e3, color=_TRUE_RED, lw=1.1)
            ax.plot(t, est[:, j] * 1e3, color=_EST_BLUE, lw=1.1, ls="--")
        if joined.any() and not joined[0]:
            ax.axvline(t[int(np.argmax(joined))], color="0.4", lw=0.8, ls=":")
        ax.set_title(f"segment {i + 1}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("tendon deviation [mm]")
    axs[0].legend(handles=[Line2D([], [], color=_TRUE_RED, label="true"),
                           Line2D([], [], color=_EST_BLUE, ls="--", label="estimated"),
                           Line2D([], [], color="0.4", ls=":", label="joins estimate")], fontsize=7)

    bottom.suptitle("(b) end-effector position: measured (red) vs estimated (blue)", fontsize=10)
    gs = bottom.add_gridspec(1, 4, width_ratios=[1, 1, 1, 1.2], wspace=0.4)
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
    center, half = scene_limits(np.concatenate([meas.reshape(-1, 3), tips_est.reshape(-1, 3),
                                                np.zeros((1, 3))]), margin=0.05)
    set_equal_3d(ax3, center, half)
    ax3.set_title("all segment tips", fontsize=9)
    ax3.tick_params(labelsize=6)
    fig.suptitle(run_title(result), y=1.02)
    _save(fig, path)
    return fig

