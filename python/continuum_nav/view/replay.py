"""Replaying finished runs: the folder ``continuum-nav run`` writes, or a case of a benchmark.

A :class:`Replay` holds the per-tick arrays of one run (those of :class:`continuum_nav.Result`,
read back from ``trajectory.parquet`` or straight from a re-simulation) and turns tick i into a
:class:`~.frame.Frame`. The navigator's vectors are not stored in a run, so they are recomputed
for the drawn tick only, with one ``Navigator.command_info`` call on the recorded estimate
against the recorded (true) spheres.

Benchmark folders (``continuum-nav bench --out DIR``) store one row per case and method
(``cases.parquet`` or ``cases.csv``) and the generator settings (``summary.json``); a case is
rebuilt with :func:`continuum_nav.bench.make_case` and re-simulated with ``cn.simulate``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .frame import Frame
from .geometry import fibonacci_sphere

__all__ = ["Replay", "BenchCase", "load_run_dir", "is_run_dir", "bench_cases", "load_bench_case", "ReplayError"]


class ReplayError(ValueError):
    """A run or benchmark folder that cannot be replayed (message names the file and the key)."""


@dataclass
class Replay:
    """The per-tick arrays of one run. T ticks, N segments, K spheres.

    Attributes: t (T,) [s]; q_true, q_est, commands (T, 3N) [m], [m/s]; measurements (T, N, 3);
    goals (T, 3); spheres (T, K, 4); clearance, tip_error (T,) [m]; ready (T,) bool;
    active_segments (T,); scenario; method; label (for the panel); metrics (dict, may be empty).
    """

    t: np.ndarray
    q_true: np.ndarray
    q_est: np.ndarray
    commands: np.ndarray
    measurements: np.ndarray
    goals: np.ndarray
    spheres: np.ndarray
    clearance: np.ndarray
    tip_error: np.ndarray
    ready: np.ndarray
    active_segments: np.ndarray
    scenario: Any
    method: str
    label: str
    metrics: dict[str, Any]

    def __post_init__(self) -> None:
        import continuum_nav as cn

        self._cn = cn
        self.robot = self.scenario.robot()
        d = self.scenario.to_dict()
        gains = dict(d.get("navigator") or {})
        gains.pop("method", None)
        self.navigator = cn.Navigator(self.robot, self.method, dt=float(self.scenario.dt), **gains)
        s = d.get("sensor") or {}
        self.point_model = s.get("obstacle_model", "spheres") == "points"
        self._unit = fibonacci_sphere(int(s.get("points_per_obstacle", 64)))

    @classmethod
    def from_result(cls, result: Any, label: str) -> "Replay":
        """From a :class:`continuum_nav.Result`."""
        return cls(t=np.asarray(result.t), q_true=np.asarray(result.q_true), q_est=np.asarray(result.q_est),
                   commands=np.asarray(result.commands), measurements=np.asarray(result.measurements),
                   goals=np.asarray(result.goals), spheres=np.asarray(result.spheres),
                   clearance=np.asarray(result.clearance), tip_error=np.asarray(result.tip_error),
                   ready=np.asarray(result.ready, dtype=bool), active_segments=np.asarray(result.active_segments),
                   scenario=result.scenario, method=str(result.method), label=label, metrics=dict(result.metrics))

    @property
    def n_ticks(self) -> int:
        return int(self.t.shape[0])

    def surface_points(self, i: int) -> np.ndarray:
        """(K*P, 3) sampled sphere surfaces at tick i (what a point sensor samples), or (0, 3)."""
        if not self.point_model or self.spheres.shape[1] == 0:
            return np.zeros((0, 3))
        s = self.spheres[i]
        return (s[:, None, :3] + self._unit[None] * s[:, 3, None, None]).reshape(-1, 3)

    def frame(self, i: int) -> Frame:
        """Tick i (clamped to the run) as a frame; the vectors recomputed by the navigator."""
        i = int(np.clip(i, 0, self.n_ticks - 1))
        spheres = self.spheres[i]
        info = None
        if bool(self.ready[i]):
            self.navigator.goal = self.goals[i]
            obs = self._cn.Spheres(spheres) if spheres.shape[0] else None
            _, info = self.navigator.command_info(self.q_est[i], obs)
        return Frame(t=float(self.t[i]), tick=i, q_true=self.q_true[i], q_est=self.q_est[i],
                     readings=self.measurements[i], spheres=spheres, cloud=np.zeros((0, 3)), goal=self.goals[i],
                     u=self.commands[i], info=info, ready=bool(self.ready[i]),
                     active_segments=int(self.active_segments[i]), clearance=float(self.clearance[i]),
                     tip_error=float(self.tip_error[i]))


def is_run_dir(path: str | Path) -> bool:
    """Whether ``path`` is a folder holding ``trajectory.parquet`` (a ``continuum-nav run`` output)."""
    p = Path(path)
    return p.is_dir() and (p / "trajectory.parquet").is_file()


def _stack(cols: dict[str, np.ndarray], fmt: str, n: int, file: Path) -> np.ndarray:
    try:
        return np.column_stack([np.asarray(cols[fmt.format(j)], dtype=np.float64) for j in range(n)])
    except KeyError as e:
        raise ReplayError(f"{file}: missing column {e.args[0]!r}") from None


def _xyz(cols: dict[str, np.ndarray], prefix: str, axes: tuple[str, ...], file: Path) -> np.ndarray:
    try:
        return np.column_stack([np.asarray(cols[f"{prefix}_{a}"], dtype=np.float64) for a in axes])
    except KeyError as e:
        raise ReplayError(f"{file}: missing column {e.args[0]!r}") from None


def load_run_dir(path: str | Path) -> Replay:
    """Reads a ``continuum-nav run`` folder: ``trajectory.parquet`` (with its metadata) and, when
    present, ``metrics.json`` and ``scenario.toml`` (which takes precedence over the metadata copy).

    Raises:
        ReplayError: missing or unreadable files or columns.
    """
    import continuum_nav as cn
    from ..trajectory import read_trajectory, read_trajectory_metadata

    root = Path(path)
    file = root / "trajectory.parquet"
    if not file.is_file():
        raise ReplayError(f"{root}: not a run folder (no trajectory.parquet)")
    try:
        cols = read_trajectory(file)
        meta = read_trajectory_metadata(file)
    except Exception as e:
        raise ReplayError(f"{file}: cannot read the trajectory ({type(e).__name__}: {e})") from None
    toml_file = root / "scenario.toml"
    try:
        if toml_file.is_file():
            scenario = cn.Scenario.from_toml(toml_file.read_text())
        elif meta.get("scenario_toml"):
            scenario = cn.Scenario.from_toml(meta["scenario_toml"])
        else:
            raise ReplayError(f"{root}: no scenario.toml and no scenario in the trajectory metadata")
    except ValueError as e:
        if isinstance(e, ReplayError):
            raise
        raise ReplayError(f"{toml_file}: {e}") from None
    n = int(meta.get("n_segments") or scenario.robot().n_segments)
    ns = meta.get("n_spheres")
    k = int(ns) if ns is not None else len([c for c in cols if re.fullmatch(r"sphere_\d+_x", c)])
    T = int(np.asarray(cols["t"]).shape[0]) if "t" in cols else 0
    if T == 0:
        raise ReplayError(f"{file}: the trajectory has no ticks")
    xyz = ("x", "y", "z")
    meas = np.stack([_xyz(cols, f"meas_{i}", xyz, file) for i in range(n)], axis=1)
    spheres = (np.stack([_xyz(cols, f"sphere_{j}", ("x", "y", "z", "r"), file) for j in range(k)], axis=1)
               if k else np.zeros((T, 0, 4)))
    for c in ("clearance", "tip_error", "ready", "active_segments"):
        if c not in cols:
            raise ReplayError(f"{file}: missing column {c!r}")
    metrics: dict[str, Any] = {}
    mfile = root / "metrics.json"
    if mfile.is_file():
        try:
            metrics = json.loads(mfile.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ReplayError(f"{mfile}: {e}") from None
    method = str(meta.get("method") or metrics.get("method") or scenario.method)
    return Replay(
        t=np.asarray(cols["t"], dtype=np.float64),
        q_true=_stack(cols, "q_true_{}", 3 * n, file),
        q_est=_stack(cols, "q_est_{}", 3 * n, file),
        commands=_stack(cols, "u_{}", 3 * n, file),
        measurements=meas,
        goals=_xyz(cols, "goal", xyz, file),
        spheres=spheres,
        clearance=np.asarray(cols["clearance"], dtype=np.float64),
        tip_error=np.asarray(cols["tip_error"], dtype=np.float64),
        ready=np.asarray(cols["ready"], dtype=bool),
        active_segments=np.asarray(cols["active_segments"]),
        scenario=scenario,
        method=method,
        label=f"{root.name}: {scenario.name or 'scenario'} ({method})",
        metrics=metrics,
    )


# ---------------------------------------------------------------------------- benchmarks


@dataclass(frozen=True)
class BenchCase:
    """One row of a benchmark table: case name, method and the recorded outcome."""

    case: str
    method: str
    family: str
    seed: int | None
    success: bool | None
    collided: bool | None
    min_clearance: float | None
    ticks: int | None
    error: str | None

    @property
    def label(self) -> str:
        if self.error:
            tag = "error"
        else:
            tag = "success" if self.success else ("collided" if self.collided else "not reached")
        return f"{self.case} / {self.method} ({tag})"


def _read_rows(root: Path) -> list[dict[str, Any]]:
    pq_file, csv_file = root / "cases.parquet", root / "cases.csv"
    if pq_file.is_file():
        import pyarrow.parquet as pq

        try:
            return pq.read_table(pq_file).to_pylist()
        except Exception as e:
            raise ReplayError(f"{pq_file}: cannot read ({type(e).__name__}: {e})") from None
    if csv_file.is_file():
        import csv

        with csv_file.open(newline="") as fh:
            return [{k: (v if v != "" else None) for k, v in r.items()} for r in csv.DictReader(fh)]
    raise ReplayError(f"{root}: not a benchmark folder (no cases.parquet or cases.csv)")


def _flag(v: Any) -> bool | None:
    if v is None:
        return None
    if isinstance(v, str):
        return v.strip().lower() in ("true", "1", "yes")
    return bool(v)


def _num(v: Any) -> float | None:
    try:
        return None if v is None else float(v)
    except (TypeError, ValueError):
        return None


def bench_cases(path: str | Path) -> list[BenchCase]:
    """The rows of a benchmark folder, in file order.

    Raises:
        ReplayError: no readable case table, or a row without 'case' / 'method'.
    """
    root = Path(path)
    if not root.is_dir():
        raise ReplayError(f"{root}: no such benchmark folder")
    out = []
    for i, r in enumerate(_read_rows(root)):
        if not r.get("case") or not r.get("method"):
            raise ReplayError(f"{root}: row {i} has no 'case' or 'method'")
        seed = _num(r.get("seed"))
        ticks = _num(r.get("ticks"))
        out.append(BenchCase(case=str(r["case"]), method=str(r["method"]), family=str(r.get("family") or ""),
                             seed=None if seed is None else int(seed), success=_flag(r.get("success")),
                             collided=_flag(r.get("collided")), min_clearance=_num(r.get("min_clearance")),
                             ticks=None if ticks is None else int(ticks), error=r.get("error")))
    if not out:
        raise ReplayError(f"{root}: the case table is empty")
    return out


def _overrides(root: Path) -> dict[str, Any]:
    """The --navigator overrides recorded in summary.json ("k=v, k=v"), parsed like the CLI does."""
    f = root / "summary.json"
    if not f.is_file():
        return {}
    try:
        meta = (json.loads(f.read_text()).get("meta") or {})
    except (OSError, json.JSONDecodeError) as e:
        raise ReplayError(f"{f}: {e}") from None
    text = meta.get("navigator")
    if not text:
        return {}
    from ..bench.cli import parse_overrides

    try:
        return parse_overrides([item.strip() for item in str(text).split(", ") if item.strip()])
    except ValueError as e:
        raise ReplayError(f"{f}: meta.navigator: {e}") from None


def load_bench_case(path: str | Path, row: BenchCase) -> tuple[Replay, str | None]:
    """Rebuilds ``row``'s case (family, base seed and index from its name) and re-simulates it.

    Returns:
        (the replay, a warning or None): the warning says when the re-simulation does not
        reproduce the recorded tick count or minimum clearance (another version or settings).

    Raises:
        ReplayError: a case name that is not ``<family>-<seed>-<index>`` or a family unknown here.
    """
    import continuum_nav as cn
    from ..bench.families import FAMILIES, make_case

    root = Path(path)
    stored = root / "cases" / f"{row.case}.toml"  # bench --robot / --cases keep the scenario files
    m = re.fullmatch(r"(.+)-(\d+)-(\d+)", row.case)
    if stored.is_file():
        case = cn.Scenario.from_file(str(stored)).to_dict()
    elif not m or m.group(1) not in FAMILIES:
        raise ReplayError(f"{root}: case {row.case!r}: expected a generated case named <family>-<seed>-<index> "
                          f"with family one of {', '.join(FAMILIES)}, or its scenario file {stored}")
    else:
        case = make_case(m.group(1), int(m.group(2)), int(m.group(3))).scenario
    ov = _overrides(root)
    if ov:
        case = {**case, "navigator": {**case.get("navigator", {}), **ov}}
    scenario = cn.Scenario.from_dict(case)
    seed = row.seed if row.seed is not None else int(case.get("seed", 0) or 0)
    result = cn.simulate(scenario, method=row.method, seed=seed)
    warning = None
    mc = result.metrics.get("min_clearance")
    if row.ticks is not None and int(result.metrics["ticks"]) != row.ticks:
        warning = f"re-simulation ran {result.metrics['ticks']} ticks, the table records {row.ticks}"
    elif row.min_clearance is not None and mc is not None and np.isfinite(mc) and abs(mc - row.min_clearance) > 1e-9:
        warning = f"re-simulation min clearance {mc * 1e3:.3f} mm, the table records {row.min_clearance * 1e3:.3f} mm"
    return Replay.from_result(result, label=row.label), warning
