"""Write every output of a run into one folder, crash-safely.

``write_run(result, out_dir)`` produces:

=====================  ====================================================================
file                   content
=====================  ====================================================================
``metrics.json``       ``result.metrics`` as JSON (numpy scalars converted, +-inf/NaN -> null)
``scenario.toml``      the scenario that was run (``result.scenario.to_toml()``)
``trajectory.parquet`` per-tick table (columns: :mod:`continuum_nav.trajectory`)
``snapshots.png``      robot, obstacles and goal at the run's events (:func:`plots.snapshot_figure`)
``clearance.png``      clearance and tip error over time (:func:`plots.clearance_figure`)
``estimation.png``     true vs estimated tendon states and tips (:func:`plots.estimation_figure`)
``animation.gif``      only with ``animate=True`` (:func:`animation.animate`; real time)
``animation.mp4``      instead of the GIF with ``animation_format="mp4"`` (or ``"auto"`` and ffmpeg found)
``run.mcap``           ROS 2 MCAP recording unless ``mcap=False`` (:mod:`continuum_nav.mcaplog`)
=====================  ====================================================================

Everything is first written into a hidden sibling folder ``.<name>.partial-XXXX`` and moved into
place only when all files are complete; an existing ``out_dir`` is moved aside, replaced and then
deleted. A run that fails part-way therefore never leaves a folder that looks complete (and an
older complete output stays untouched).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, NamedTuple

import numpy as np

from . import animation, mcaplog, plots, trajectory

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = ["OUTPUTS", "OUTPUT_FILES", "Output", "json_safe", "planned_outputs", "write_run"]

class Output(NamedTuple):
    """One output of a run folder."""

    file: str
    description: str
    #: ``write(result, path, **options)`` (options only for the animations)
    write: Callable[..., Any]


#: Every output of a run folder, in writing order (the one table behind the CLI, the docs and
#: :func:`write_run`). Writers look their module functions up at call time.
OUTPUTS: dict[str, Output] = {
    "metrics": Output("metrics.json", "metrics", lambda r, p: _write_metrics(r, p)),
    "scenario": Output("scenario.toml", "scenario file", lambda r, p: _write_scenario(r, p)),
    "trajectory": Output("trajectory.parquet", "trajectory table", lambda r, p: trajectory.write_trajectory(r, p)),
    "snapshots": Output("snapshots.png", "snapshot figure", lambda r, p: plots.snapshot_figure(r, path=p)),
    "clearance": Output("clearance.png", "clearance figure", lambda r, p: plots.clearance_figure(r, path=p)),
    "estimation": Output("estimation.png", "estimation figure", lambda r, p: plots.estimation_figure(r, path=p)),
    "animation": Output("animation.gif", "animation", lambda r, p, **kw: animation.animate(r, p, **kw)),
    "video": Output("animation.mp4", "animation (MP4)", lambda r, p, **kw: animation.animate(r, p, **kw)),
    "mcap": Output("run.mcap", "MCAP recording", lambda r, p: mcaplog.write_mcap(r, p)),
}

#: Output name -> file name, in writing order.
OUTPUT_FILES: dict[str, str] = {k: o.file for k, o in OUTPUTS.items()}

#: Progress callback: ``progress(description, done, total)``, called before each step (with the
#: number of steps done so far) and once more at the end with ``done == total``.
Progress = Callable[[str, int, int], None]


def json_safe(obj: Any) -> Any:
    """A copy of ``obj`` that ``json.dumps`` accepts and that reads back equal.

    numpy scalars become Python numbers/bools, arrays and tuples become lists, non-finite floats
    (inf, -inf, NaN) become None, mapping keys become strings.
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def planned_outputs(animate: bool = False, mcap: bool = True, animation_format: str = "gif") -> list[str]:
    """Names (keys of :data:`OUTPUT_FILES`) that :func:`write_run` writes with these options.

    ``animation_format`` (``gif``, ``mp4`` or ``auto``: :func:`animation.choose_format`) picks
    ``animation`` (GIF) or ``video`` (MP4) when ``animate``."""
    anim = ({"gif": "animation", "mp4": "video"}[animation.choose_format(animation_format)] if animate else None)
    return [k for k in OUTPUT_FILES
            if (k not in ("animation", "video") or k == anim) and (k != "mcap" or mcap)]


def _write_metrics(result: AnyResult, path: Path) -> None:
    text = json.dumps(json_safe(dict(result.metrics)), indent=2, sort_keys=True, allow_nan=False)
    path.write_text(text + "\n")


def _write_scenario(result: AnyResult, path: Path) -> None:
    if result.scenario is None:
        raise ValueError("result: expected a scenario attached to the result, got None")
    path.write_text(result.scenario.to_toml())


def write_run(
    result: AnyResult,
    out_dir: str | Path,
    animate: bool = False,
    mcap: bool = True,
    progress: Progress | None = None,
    animation_format: str = "gif",
    animation_options: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write all outputs of ``result`` into ``out_dir`` (files in the module docstring).

    Args:
        result: the run.
        out_dir: the folder to create (or replace). Its parent is created if needed.
        animate: also write the animation (slowest output).
        animation_format: ``gif`` (``animation.gif``), ``mp4`` (``animation.mp4``, needs ffmpeg) or
            ``auto`` (MP4 when ffmpeg is found).
        animation_options: keyword arguments of :func:`animation.animate` (``fps``, ``speed``, ...).
        mcap: write ``run.mcap``.
        progress: optional ``progress(description, done, total)`` callback (see :data:`Progress`).

    Returns:
        Output name (``metrics``, ``scenario``, ``trajectory``, ``snapshots``, ``clearance``,
        ``estimation``, ``animation`` or ``video``, ``mcap``; those written) -> final path.

    Raises:
        Whatever a writer raised; then nothing is left at ``out_dir`` that was not there before.
    """
    out_dir = Path(out_dir).absolute()
    parent = out_dir.parent
    parent.mkdir(parents=True, exist_ok=True)
    names = planned_outputs(animate=animate, mcap=mcap, animation_format=animation_format)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=parent))
    try:
        for i, name in enumerate(names):
            if progress is not None:
                progress(f"writing {OUTPUTS[name].description} ({OUTPUTS[name].file})", i, len(names))
            kw = dict(animation_options or {}) if name in ("animation", "video") else {}
            OUTPUTS[name].write(result, tmp / OUTPUTS[name].file, **kw)
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; give it a normal folder's mode
        _replace_dir(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if progress is not None:
        progress("done", len(names), len(names))
    return {name: out_dir / OUTPUT_FILES[name] for name in names}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _replace_dir(new: Path, target: Path) -> None:
    """Move folder ``new`` to ``target``; an existing ``target`` is moved aside first and removed
    after the rename (if the rename fails, it is moved back)."""
    if not target.exists() and not target.is_symlink():
        os.replace(new, target)
        return
    if not target.is_dir() or target.is_symlink():
        raise FileExistsError(f"out_dir: expected a folder (or nothing) at {target}, got a file")
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    old.rmdir()
    os.replace(target, old)
    try:
        os.replace(new, target)
    except BaseException:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)
