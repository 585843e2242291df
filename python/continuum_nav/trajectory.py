"""Per-tick trajectory table of a run: one row per tick, flat numeric columns.

Written as Parquet (``trajectory.parquet``, via pyarrow) or, when the path ends in ``.csv``, as
CSV. N is the number of segments, K the number of obstacle spheres; segment, tendon and sphere
indices are 0-based (segment 0 is at the base). All lengths are in metres, times in seconds.

==================================  =========  ===============================================
column                              type       meaning
==================================  =========  ===============================================
``t``                               float64    time of the tick [s]
``q_true_{j}``, j = 0..3N-1         float64    true tendon deviation ``q[j]`` [m] at the start
                                               of the tick; ``j = 3*i + l`` is tendon l of
                                               segment i
``q_est_{j}``                       float64    estimated tendon deviation [m] after the tick's
                                               EKF step
``u_{j}``                           float64    commanded tendon rate [m/s] applied in the tick
``tip_true_{i}_{x,y,z}``            float64    true tip position of segment i [m] (world)
``tip_est_{i}_{x,y,z}``             float64    estimated tip position of segment i [m]
``meas_{i}_{x,y,z}``                float64    tip sensor reading of segment i [m]; NaN when
                                               the reading was missing
``goal_{x,y,z}``                    float64    active goal [m]
``sphere_{k}_{x,y,z,r}``            float64    obstacle sphere k: centre [m] and radius [m]
                                               (ground truth)
``clearance``                       float64    min over the body of distance to any obstacle
                                               surface minus body radius [m]; +inf without
                                               obstacles; < 0 is a collision
``tip_error``                       float64    distance of the true end effector from the
                                               goal [m]
``ready``                           bool       the estimator had converged (navigation active)
``active_segments``                 int32      number of segments in the estimate
==================================  =========  ===============================================

The Parquet file also carries key-value metadata under ``continuum_nav``: a JSON object with
``format`` (1), ``scenario`` (name), ``method``, ``seed``, ``n_segments``, ``n_spheres``,
``dt`` [s] and ``scenario_toml`` (the full scenario), readable with
:func:`read_trajectory_metadata`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = ["trajectory_columns", "write_trajectory", "read_trajectory", "read_trajectory_metadata"]

_XYZ = ("x", "y", "z")
_META_KEY = b"continuum_nav"
FORMAT_VERSION = 1


def trajectory_columns(result: AnyResult) -> dict[str, np.ndarray]:
    """The columns of :func:`write_trajectory` as a name -> (T,) array dict, in file order."""
    T = int(np.asarray(result.t).shape[0])
    q_true = np.asarray(result.q_true, dtype=np.float64).reshape(T, -1)
    q_est = np.asarray(result.q_est, dtype=np.float64).reshape(T, -1)
    u = np.asarray(result.commands, dtype=np.float64).reshape(T, -1)
    tips_true = np.asarray(result.tips_true, dtype=np.float64).reshape(T, -1, 3)
    tips_est = np.asarray(result.tips_est, dtype=np.float64).reshape(T, -1, 3)
    meas = np.asarray(result.measurements, dtype=np.float64).reshape(T, -1, 3)
    goals = np.asarray(result.goals, dtype=np.float64).reshape(T, 3)
    spheres = np.asarray(result.spheres, dtype=np.float64).reshape(T, -1, 4)

    cols: dict[str, np.ndarray] = {"t": np.asarray(result.t, dtype=np.float64)}
    for prefix, arr in (("q_true", q_true), ("q_est", q_est), ("u", u)):
        cols.update({f"{prefix}_{j}": arr[:, j] for j in range(arr.shape[1])})
    for prefix, arr3 in (("tip_true", tips_true), ("tip_est", tips_est), ("meas", meas)):
        for i in range(arr3.shape[1]):
            cols.update({f"{prefix}_{i}_{a}": arr3[:, i, c] for c, a in enumerate(_XYZ)})
    cols.update({f"goal_{a}": goals[:, c] for c, a in enumerate(_XYZ)})
    for k in range(spheres.shape[1]):
        cols.update({f"sphere_{k}_{a}": spheres[:, k, c] for c, a in enumerate(("x", "y", "z", "r"))})
    cols["clearance"] = np.asarray(result.clearance, dtype=np.float64).reshape(T)
    cols["tip_error"] = np.asarray(result.tip_error, dtype=np.float64).reshape(T)
    cols["ready"] = np.asarray(result.ready, dtype=bool).reshape(T)
    cols["active_segments"] = np.asarray(result.active_segments).reshape(T).astype(np.int32)
    return cols


def _metadata(result: AnyResult) -> dict[str, Any]:
    sc = getattr(result, "scenario", None)
    meta: dict[str, Any] = {
        "format": FORMAT_VERSION,
        "scenario": getattr(sc, "name", None),
        "method": getattr(result, "method", None),
        "seed": int(getattr(result, "seed", 0)),
        "n_segments": int(np.asarray(result.tips_true).shape[1]),
        "n_spheres": int(np.asarray(result.spheres).shape[1]),
        "dt": float(getattr(sc, "dt")) if sc is not None else None,
    }
    if sc is not None:
        try:
            meta["scenario_toml"] = sc.to_toml()
        except Exception:  # metadata is a convenience; never fail the table for it
            meta["scenario_toml"] = None
    return meta


def write_trajectory(result: AnyResult, path: str | Path) -> Path:
    """Write the per-tick table of ``result`` (columns in the module docstring).

    Args:
        result: a :class:`continuum_nav.Result`.
        path: destination; ``.csv`` writes CSV, anything else Parquet (zstd-compressed).

    Returns:
        The path written.
    """
    import pyarrow as pa

    path = Path(path)
    cols = trajectory_columns(result)
    table = pa.table(cols)
    if path.suffix.lower() == ".csv":
        import pyarrow.csv as pacsv

        pacsv.write_csv(table, path)
    else:
        import pyarrow.parquet as pq

        meta = {_META_KEY: json.dumps(_metadata(result)).encode()}
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
        pq.write_table(table, path, compression="zstd")
    return path


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file of :func:`write_trajectory` back as a name -> (T,) numpy array dict.

    CSV files are read with the column types of the module docstring (``ready`` bool,
    ``active_segments`` int32, the rest float64; ``inf``/``nan`` parse as floats).
    """
    import pyarrow as pa

    path = Path(path)
    if path.suffix.lower() == ".csv":
        import pyarrow.csv as pacsv

        import csv

        with open(path, newline="") as f:
            names = next(csv.reader(f), [])
        types = {
            name: (pa.bool_() if name == "ready" else pa.int32() if name == "active_segments" else pa.float64())
            for name in names
        }
        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(column_types=types))
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def read_trajectory_metadata(path: str | Path) -> dict[str, Any]:
    """The ``continuum_nav`` metadata of a Parquet trajectory (empty dict for CSV / none)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        return {}
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(_META_KEY)
    return json.loads(raw) if raw else {}
