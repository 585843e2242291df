"""Animated GIF of a run: true and estimated backbone, obstacle spheres, goal and tip path.

Frames are drawn with matplotlib on an Agg canvas (one figure, artists updated per frame) and
encoded with Pillow. The backbone curves of all frames come from one ``robot.backbone`` call.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from .plots import new_figure, run_title, scene_legend_handles, set_equal_3d
from .scene import POINTS_PER_SEGMENT, backbones, scene_limits, segment_colors, segment_slices, sphere_extent_points, sphere_mesh

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = ["animate", "frame_indices"]


def frame_indices(n_ticks: int, max_frames: int) -> np.ndarray:
    """Tick indices of the frames: ``min(max_frames, n_ticks)`` ticks spread evenly from the
    first to the last tick (both included), strictly increasing."""
    if n_ticks <= 0 or max_frames <= 0:
        return np.zeros(0, dtype=int)
    m = min(int(max_frames), int(n_ticks))
    if m == 1:
        return np.array([n_ticks - 1], dtype=int)
    return np.round(np.linspace(0, n_ticks - 1, m)).astype(int)


def animate(
    result: AnyResult,
    path: str | Path,
    fps: float = 20,
    max_frames: int = 100,
    size: tuple[float, float] = (6.0, 6.0),
    dpi: float = 80,
) -> int:
    """Write an animated GIF of ``result`` to ``path``.

    Args:
        result: the run.
        path: destination (.gif).
        fps: frames per second of playback (GIF delays are whole centiseconds).
        max_frames: most frames; the ticks are subsampled evenly (first and last included).
        size: figure size [inch]; the GIF is ``size * dpi`` pixels.
        dpi: pixels per inch.

    Returns:
        The number of frames written (``min(max_frames, result.n_ticks)``).
    """
    from PIL import Image

    if fps <= 0:
        raise ValueError(f"fps: expected a positive number, got {fps}")
    path = Path(path)
    t = np.asarray(result.t, dtype=np.float64)
    idx = frame_indices(len(t), max_frames)
    if len(idx) == 0:
        raise ValueError("result: expected at least one tick, got 0")
    pps = POINTS_PER_SEGMENT
    bt, be = backbones(result, idx, pps)
    spheres = np.asarray(result.spheres, dtype=np.float64)
    spheres = spheres.reshape(spheres.shape[0], -1, 4)
    tips = np.asarray(result.tips_true, dtype=np.float64)
    goals = np.asarray(result.goals, dtype=np.float64)
    active = np.asarray(result.active_segments).reshape(-1)
    n = int(tips.shape[1])
    colors = segment_colors(n)
    center, half = scene_limits(np.concatenate([bt.reshape(-1, 3), tips[:, -1], goals,
                                                sphere_extent_points(spheres[idx]), np.zeros((1, 3))]))

    fig = new_figure(size, dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    set_equal_3d(ax, center, half)
    ax.tick_params(labelsize=7)
    fig.suptitle(run_title(result), fontsize=10)
    fig.legend(handles=scene_legend_handles(colors), loc="lower center", ncol=3, fontsize=7, frameon=False)
    seg_lines = [ax.plot([], [], [], color=c, lw=3.0, solid_capstyle="round")[0] for c in colors]
    est_line = ax.plot([], [], [], color="k", lw=1.2, ls="--")[0]
    path_line = ax.plot([], [], [], color="0.45", lw=0.9)[0]
    goal_mark = ax.plot([], [], [], "o", color="#d62728", ms=6)[0]
    step = float(np.min(np.diff(t[idx]))) if len(idx) > 1 else 1.0
    decimals = max(2, int(math.ceil(-math.log10(step))) if step > 0 else 3)
    label = ax.text2D(0.02, 0.96, "", transform=ax.transAxes, fontsize=9)

    static = bool(spheres.shape[1] == 0 or np.all(spheres == spheres[:1]))
    sphere_artists: list[Any] = []

    def draw_spheres(k: int) -> None:
        for a in sphere_artists:
            a.remove()
        sphere_artists.clear()
        for c in spheres[k]:
            if np.all(np.isfinite(c)) and c[3] > 0:
                sphere_artists.append(ax.plot_wireframe(*sphere_mesh(c[:3], c[3]), color="k", lw=0.35, alpha=0.8))

    frames: list[Image.Image] = []
    slices = segment_slices(n, pps)
    for f, k in enumerate(idx):
        k = int(k)
        for line, sl in zip(seg_lines, slices):
            p = bt[f, sl]
            line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        n_est = int(active[k])
        pe = be[f, : n_est * pps + 1] if n_est > 0 else np.zeros((0, 3))
        est_line.set_data_3d(pe[:, 0], pe[:, 1], pe[:, 2])
        tp = tips[: k + 1, -1]
        path_line.set_data_3d(tp[:, 0], tp[:, 1], tp[:, 2])
        goal_mark.set_data_3d([goals[k, 0]], [goals[k, 1]], [goals[k, 2]])
        if f == 0 or not static:
            draw_spheres(k)
        label.set_text(f"t = {t[k]:.{decimals}f} s")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=255, dither=Image.Dither.NONE))

    duration_ms = max(10, int(round(1000.0 / fps / 10.0)) * 10)
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:], duration=duration_ms,
                   loop=0, optimize=False, disposal=1)
    return len(frames)
