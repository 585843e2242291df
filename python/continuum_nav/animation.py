"""Animation of a run (GIF, or MP4 through ffmpeg): true and estimated backbone, obstacle spheres,
goal and tip path.

Playback is real time by default: frame ``j`` shows the tick nearest to ``t0 + j * speed / fps``,
so a 25 s run plays for 25 s at ``speed = 1`` and 12.5 s at ``speed = 2``, whatever the frame
rate. Frames are drawn with matplotlib on an Agg canvas (one figure, artists updated per frame),
cropped to the drawn content (the crop box of the first frame, whose 3D box already spans every
later frame's data), then encoded: GIF with Pillow (one shared palette, so unchanged pixels stay
unchanged between frames and the file stays small), MP4 (H.264) by piping raw frames to an
``ffmpeg`` executable, the one on ``PATH`` or the one the ``imageio-ffmpeg`` package ships
(extra ``[video]``). The backbone curves of all frames come from one ``robot.backbone`` call.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from .figure_text import fit_titles
from .plots import _GOAL_STYLE, _TIP_PATH_STYLE, new_figure, run_title, scene_box, scene_legend_handles, set_box_3d
from .scene import POINTS_PER_SEGMENT, backbones, segment_colors, segment_slices, sphere_extent_points, sphere_mesh

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = ["FORMATS", "animate", "choose_format", "cli_options", "ffmpeg_exe", "frame_indices", "frame_plan", "parse_size"]

#: Animation formats: file suffix -> default frames per second of playback.
FORMATS: dict[str, float] = {"gif": 10.0, "mp4": 25.0}
#: Figure height [inch] the default layout (fonts, legend) is drawn for.
HEIGHT = 5.0
#: Default pixels per inch (a frame of about 460 x 390 pixels after cropping).
DPI = 80.0
#: Width [inch] of the legend column right of the 3D box.
LEGEND_WIDTH = 1.9
#: Largest frame side [pixels] (8K), against typing errors that would allocate gigabytes.
MAX_SIDE = 7680


def parse_size(text: str, what: str = "size") -> tuple[int, int]:
    """``"1920x1080"`` -> (1920, 1080): frame width and height [pixels].

    Raises:
        ValueError: not ``WxH`` with whole numbers from 16 to :data:`MAX_SIDE` (the message names ``what``).
    """
    parts = str(text).strip().lower().replace("×", "x").split("x")
    try:
        w, h = (int(p) for p in parts) if len(parts) == 2 else (None, None)
    except ValueError:
        w = h = None
    if w is None or h is None or not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE):
        raise ValueError(f"{what}: expected WIDTHxHEIGHT in pixels, each from 16 to {MAX_SIDE} (e.g. 1920x1080), got {text!r}")
    return w, h


def _check_dpi(dpi: float, what: str = "dpi") -> float:
    if not (isinstance(dpi, (int, float)) and not isinstance(dpi, bool) and math.isfinite(dpi) and 10 <= dpi <= 1000):
        raise ValueError(f"{what}: expected pixels per inch from 10 to 1000, got {dpi!r}")
    return float(dpi)


def _check_room(size: tuple[int, int], dpi: float, what: str = "size") -> None:
    """The scene needs an inch beside the legend column."""
    if size[0] / dpi - LEGEND_WIDTH < 1.0:
        raise ValueError(f"{what}: {size[0]}x{size[1]} pixels at {dpi:g} dpi leave no room for the scene beside the "
                         f"{LEGEND_WIDTH} inch legend; make it wider (at least {math.ceil((LEGEND_WIDTH + 1.0) * dpi)} pixels) or lower the dpi")


def _resolve_dpi(size: tuple[int, int] | None, dpi: float | None) -> float:
    """The dpi given, else the default: :data:`DPI`, or with ``size`` its height over :data:`HEIGHT`."""
    return dpi if dpi is not None else (size[1] / HEIGHT if size is not None else DPI)


def cli_options(size: str | None, dpi: float | None) -> dict[str, Any]:
    """The :func:`animate` keywords of the command line's ``--size WxH`` and ``--dpi D`` (those given).

    Raises:
        ValueError: a bad value (the message names the option).
    """
    out: dict[str, Any] = {}
    if size is not None:
        out["size"] = parse_size(size, "--size")
    if dpi is not None:
        out["dpi"] = _check_dpi(dpi, "--dpi")
    if size is not None:
        _check_room(out["size"], _resolve_dpi(out["size"], out.get("dpi")), "--size")
    return out


def ffmpeg_exe() -> str | None:
    """Path of an ffmpeg executable: ``ffmpeg`` on ``PATH``, else the binary of the
    ``imageio-ffmpeg`` package; None when neither is there."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (RuntimeError, OSError):  # the package is there without a usable binary
        return None


def choose_format(fmt: str = "auto", ffmpeg: str | None | bool = True) -> str:
    """The animation format to write: ``"gif"`` or ``"mp4"``.

    Args:
        fmt: ``"auto"`` (MP4 when ffmpeg is available, else GIF), ``"gif"`` or ``"mp4"``.
        ffmpeg: the ffmpeg executable, None for none; True (default) looks it up with
            :func:`ffmpeg_exe`.

    Raises:
        ValueError: an unknown ``fmt``, or ``"mp4"`` without ffmpeg.
    """
    f = str(fmt).strip().lower()
    if f not in ("auto", *FORMATS):
        raise ValueError(f"format: expected one of auto, {', '.join(FORMATS)}, got {fmt!r}")
    exe = ffmpeg_exe() if ffmpeg is True else ffmpeg
    if f == "auto":
        return "mp4" if exe else "gif"
    if f == "mp4" and not exe:
        raise ValueError("format: mp4 needs ffmpeg (on PATH, or `pip install imageio-ffmpeg`); "
                         "use gif or auto")
    return f


def frame_indices(n_ticks: int, max_frames: int) -> np.ndarray:
    """Tick indices of ``min(max_frames, n_ticks)`` frames spread evenly from the first to the last
    tick (both included), strictly increasing."""
    if n_ticks <= 0 or max_frames <= 0:
        return np.zeros(0, dtype=int)
    m = min(int(max_frames), int(n_ticks))
    if m == 1:
        return np.array([n_ticks - 1], dtype=int)
    return np.round(np.linspace(0, n_ticks - 1, m)).astype(int)


def frame_plan(
    t: np.ndarray, fps: float, speed: float = 1.0, max_frames: int | None = None, gif: bool = False
) -> tuple[np.ndarray, float]:
    """Which ticks to show and how fast, for real-time playback scaled by ``speed``.

    Frame ``j`` shows the tick nearest to ``t[0] + j * dt_frame`` with ``dt_frame = speed / fps``
    of run time [s], up to the last tick. With ``gif``, the frame delay is rounded to whole
    centiseconds (at least 2, what browsers honour) and ``dt_frame`` follows the rounded delay,
    so the playback stays real time. When more than ``max_frames`` frames would be needed, the
    frame rate is lowered until they fit (playback speed unchanged).

    Args:
        t: (T,) tick times [s], increasing.
        fps: frames per second of playback (> 0).
        speed: run seconds per second of playback (> 0).
        max_frames: most frames, or None.
        gif: round the delay to centiseconds.

    Returns:
        (tick indices (F,), playback frames per second).
    """
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: expected a positive number, got {fps}")
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed: expected a positive number, got {speed}")
    if max_frames is not None and int(max_frames) < 1:
        raise ValueError(f"max_frames: expected a positive integer or None, got {max_frames}")
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    if t.size == 0:
        raise ValueError("result: expected at least one tick, got 0")
    span = float(t[-1] - t[0])
    cap = math.inf  # the highest frame rate that needs at most max_frames frames for the run
    if max_frames is not None and span > 0:
        cap = (int(max_frames) - 1) * speed / span if max_frames > 1 else speed / (2 * span)
    fps = min(fps, cap)
    if gif:
        delay_cs = max(2, int(round(100.0 / fps)))
        if 100.0 / delay_cs > cap:
            delay_cs = int(math.ceil(100.0 / cap))
        fps = 100.0 / delay_cs
    dt_frame = speed / fps
    n = int(math.floor(span / dt_frame + 1e-9)) + 1 if span > 0 else 1
    want = t[0] + dt_frame * np.arange(n)
    i = np.clip(np.searchsorted(t, want), 1, max(len(t) - 1, 1)) if len(t) > 1 else np.zeros(n, dtype=int)
    if len(t) > 1:
        i = np.where(np.abs(want - t[i - 1]) <= np.abs(t[i] - want), i - 1, i)
    return np.asarray(i, dtype=int), float(fps)


def _content_box(rgb: np.ndarray, pad: int = 6, even: bool = False) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) pixel bounds of the non-white content of an (H, W, 3) frame,
    padded; even width and height with ``even`` (H.264 needs them)."""
    h, w = rgb.shape[:2]
    ink = np.any(rgb < 250, axis=2)
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    if rows.size == 0:
        return 0, h, 0, w
    top, bottom = max(0, int(rows[0]) - pad), min(h, int(rows[-1]) + 1 + pad)
    left, right = max(0, int(cols[0]) - pad), min(w, int(cols[-1]) + 1 + pad)
    if even:
        bottom -= (bottom - top) % 2
        right -= (right - left) % 2
    return top, bottom, left, right


def _frames(result: AnyResult, idx: np.ndarray, height: float, dpi: float, even: bool,
            size: tuple[int, int] | None = None) -> Iterator[np.ndarray]:
    """Rendered (H, W, 3) uint8 frames of ticks ``idx``: cropped to the content, or exactly
    ``size`` = (W, H) pixels (the figure is made that size; nothing is cropped)."""
    t = np.asarray(result.t, dtype=np.float64)
    pps = POINTS_PER_SEGMENT
    bt, be = backbones(result, idx, pps)
    spheres = np.asarray(result.spheres, dtype=np.float64)
    spheres = spheres.reshape(spheres.shape[0], -1, 4)
    tips = np.asarray(result.tips_true, dtype=np.float64)
    goals = np.asarray(result.goals, dtype=np.float64)
    active = np.asarray(result.active_segments).reshape(-1)
    n = int(tips.shape[1])
    colors = segment_colors(n)
    lo, hi = scene_box(np.concatenate([bt.reshape(-1, 3), tips[:, -1], goals, sphere_extent_points(spheres[idx]),
                                       np.zeros((1, 3))]))
    # the 3D box takes a square-ish left part shaped by the data; the legend sits to its right
    legend_w = LEGEND_WIDTH
    if size is None:
        box_w = height * float(np.clip(max(hi[0] - lo[0], hi[1] - lo[1]) / (hi[2] - lo[2]), 0.7, 1.2))
    else:
        # half a pixel more: Agg truncates the canvas to whole pixels, and W/dpi*dpi may fall short
        width_in, height = (size[0] + 0.5) / dpi, (size[1] + 0.5) / dpi
        box_w = width_in - legend_w
    fig = new_figure((box_w + legend_w, height), dpi=dpi)
    canvas: Any = fig.canvas
    # a fixed frame is not cropped: keep the axis labels off its bottom edge
    rect = (0.0, 0.0, box_w / (box_w + legend_w), 0.93) if size is None else (0.0, 0.05, box_w / (box_w + legend_w), 0.88)
    ax: Any = fig.add_axes(rect, projection="3d")
    set_box_3d(ax, lo, hi, zoom=0.95)
    ax.tick_params(labelsize=7, pad=0)
    fig.suptitle(run_title(result), fontsize=10, x=box_w / (box_w + legend_w) / 2 + 0.02)
    fig.legend(handles=scene_legend_handles(colors), loc="center left", fontsize=8, frameon=False,
               bbox_to_anchor=(box_w / (box_w + legend_w) - 0.02, 0.5))
    fit_titles(fig)
    seg_lines = [ax.plot([], [], [], color=c, lw=3.0, solid_capstyle="round")[0] for c in colors]
    est_line = ax.plot([], [], [], color="k", lw=1.2, ls="--")[0]
    path_line = ax.plot([], [], [], **_TIP_PATH_STYLE)[0]
    goal_mark = ax.plot([], [], [], ls="", ms=12, zorder=10, **_GOAL_STYLE)[0]
    step = float(np.min(np.diff(t[idx]))) if len(idx) > 1 else 1.0
    decimals = min(3, max(1, int(math.ceil(-math.log10(step))) if step > 0 else 2))
    label = ax.text2D(0.03, 0.97, "", transform=ax.transAxes, fontsize=9, family="monospace")

    static = bool(spheres.shape[1] == 0 or np.all(spheres == spheres[:1]))
    sphere_artists: list[Any] = []
    slices = segment_slices(n, pps)
    crop: tuple[int, int, int, int] | None = None
    for f, k in enumerate(idx.tolist()):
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
            for a in sphere_artists:
                a.remove()
            sphere_artists.clear()
            for c in spheres[k]:
                if np.all(np.isfinite(c)) and c[3] > 0:
                    sphere_artists.append(ax.plot_wireframe(*sphere_mesh(c[:3], c[3]), color="k", lw=0.35, alpha=0.8))
        label.set_text(f"t = {t[k]:.{decimals}f} s")
        canvas.draw()
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
        if size is not None:  # exactly the asked size
            assert rgb.shape[0] == size[1] and rgb.shape[1] == size[0], (rgb.shape, size)
            yield np.ascontiguousarray(rgb)
            continue
        if crop is None:
            crop = _content_box(rgb, even=even)
        top, bottom, left, right = crop
        yield np.ascontiguousarray(rgb[top:bottom, left:right])


def _palette(key_colors: list[str], levels: int = 10) -> Any:
    """A Pillow "P" image holding a fixed palette: each key colour blended toward white in
    ``levels`` steps (lines are anti-aliased against a white background), plus a grey ramp (panes,
    grid, text). One palette for every frame keeps colours steady and frame deltas small."""
    from PIL import Image

    from .scene import hex_rgb

    rows = []
    for c in key_colors:
        rgb = np.asarray(hex_rgb(c))
        for a in np.linspace(0.0, 1.0, levels, endpoint=False):
            rows.append(rgb + a * (1.0 - rgb))
    rows += [np.full(3, g) for g in np.linspace(0.0, 1.0, 48)]
    pal = np.round(np.asarray(rows) * 255).astype(np.uint8)[:256]
    im = Image.new("P", (1, 1))
    flat = pal.reshape(-1).tolist()
    im.putpalette(flat + flat[-3:] * (256 - len(pal)))
    return im


def _write_gif(frames: Iterator[np.ndarray], path: Path, fps: float, key_colors: list[str]) -> int:
    from PIL import Image

    palette = _palette(key_colors)
    images = [Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE) for rgb in frames]
    delay_ms = int(round(1000.0 / fps))
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=delay_ms, loop=0,
                   optimize=True, disposal=1)
    return len(images)


def _write_mp4(frames: Iterator[np.ndarray], path: Path, fps: float, exe: str, crf: int = 26) -> int:
    first = next(frames)
    h, w = first.shape[:2]
    cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", f"{fps:.6g}", "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", str(crf),
           "-preset", "medium", "-movflags", "+faststart", str(path)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert proc.stdin is not None and proc.stderr is not None
    count = 0
    try:
        for rgb in _chain(first, frames):
            proc.stdin.write(rgb.tobytes())
            count += 1
    except BrokenPipeError:  # ffmpeg stopped early: its exit status and message say why
        pass
    except BaseException:  # a frame failed to render: stop ffmpeg, then re-raise
        proc.kill()
        proc.wait()
        raise
    finally:
        try:
            proc.stdin.close()
        except BrokenPipeError:
            pass
    err = proc.stderr.read().decode(errors="replace")
    if proc.wait() != 0:
        line = next((ln for ln in err.splitlines() if ln.strip()), "no message")
        raise RuntimeError(f"ffmpeg failed writing {path} ({line.strip()})")
    return count


def _chain(first: np.ndarray, rest: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    yield first
    yield from rest


def animate(
    result: AnyResult,
    path: str | Path,
    fps: float | None = None,
    speed: float = 1.0,
    max_frames: int | None = None,
    height: float = HEIGHT,
    dpi: float | None = None,
    size: tuple[int, int] | str | None = None,
) -> int:
    """Write an animation of ``result`` to ``path``: GIF for ``.gif``, MP4 (H.264) for ``.mp4``.

    Args:
        result: the run.
        path: destination; its suffix picks the format (:func:`choose_format` picks one for you).
        fps: frames per second of playback; default 10 for GIF, 25 for MP4. A GIF's frame
            delay is whole centiseconds, so its rate is rounded to 100 / k (10, 12.5, 16.7, 20, 25...).
        speed: run seconds per second of playback: 1 is real time, 2 twice as fast.
        max_frames: most frames (the frame rate is lowered to fit; the playback speed holds), or None.
        height: figure height [inch] before cropping; the width follows the scene's shape.
            Ignored with ``size``.
        dpi: pixels per inch (text and lines grow with it); default :data:`DPI`, or with
            ``size`` the frame height over :data:`HEIGHT` (the default layout, rendered sharper).
        size: (width, height) [pixels] or ``"WxH"``: every frame exactly this size (e.g.
            (1920, 1080)); None: fitted to the scene and cropped (about 460 x 390 at the
            default dpi). MP4 needs an even width and height.

    Returns:
        The number of frames written (``floor(duration / (speed / fps)) + 1``).

    Raises:
        ValueError: a bad fps, speed, max_frames, size, dpi or suffix, or ``.mp4`` without ffmpeg
            (or with an odd size).
        RuntimeError: ffmpeg failed.
    """
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"path: expected a .gif or .mp4 file, got {str(path)!r}")
    if size is not None:
        size = parse_size(size if isinstance(size, str) else "x".join(str(v) for v in size))
        if fmt == "mp4" and (size[0] % 2 or size[1] % 2):
            raise ValueError(f"size: MP4 (H.264) needs an even width and height, got {size[0]}x{size[1]}")
    dpi = _resolve_dpi(size, _check_dpi(dpi) if dpi is not None else None)
    if size is not None:
        _check_room(size, dpi)
    exe = ffmpeg_exe() if fmt == "mp4" else None
    if fmt == "mp4" and exe is None:
        choose_format("mp4", ffmpeg=None)  # raises the message naming the fix
    idx, fps_used = frame_plan(result.t, FORMATS[fmt] if fps is None else float(fps), speed, max_frames,
                               gif=fmt == "gif")
    frames = _frames(result, idx, height, dpi, even=fmt == "mp4", size=size)
    if fmt == "gif":
        n = int(np.asarray(result.tips_true).shape[1])
        keys = segment_colors(n) + [_GOAL_STYLE["color"], _TIP_PATH_STYLE["color"]]
        return _write_gif(frames, path, fps_used, keys)
    assert exe is not None
    return _write_mp4(frames, path, fps_used, exe)
