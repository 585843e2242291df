"""Mutations of the built-in scenario files for scripts/fuzz.py and tests/test_fuzz.py: keys
deleted, renamed or added, values of another type, extreme, NaN/inf, arrays swapped for tables;
TOML text mutated line by line. A mutated file must fail naming a key path or run to finite
output."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path
from typing import Any

from continuum_nav import _core

ROOT = Path(__file__).resolve().parents[1]



def builtin_scenarios() -> dict[str, str]:
    d = ROOT / "python" / "continuum_nav" / "scenarios"
    return {p.stem: p.read_text() for p in sorted(d.glob("*.toml"))}


_BUILTIN: dict[str, dict[str, Any]] = {}
_BUILTIN_TEXT: dict[str, str] = {}
SHORT = 0.05  # s: the duration every fuzzed run is cut to (a few ticks)


def _load_builtin() -> None:
    if not _BUILTIN:
        for name, text in builtin_scenarios().items():
            _BUILTIN_TEXT[name] = text
            # Read with the project's own parser (Python 3.10 has no tomllib): every key, defaults
            # included, so that mutations reach the keys a file leaves out too.
            _BUILTIN[name] = json.loads(json.dumps(_core.Scenario.from_toml(text).to_dict()))


def _paths(x: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(x, dict):
        for k, v in x.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            out += _paths(v, prefix + (i,))
    return out


def _get(x: Any, path: tuple) -> Any:
    for p in path:
        x = x[p]
    return x


def hostile(rng: random.Random, old: Any) -> Any:
    """A replacement value for a key: of another type, extreme, or of another shape."""
    choices: list[Any] = [float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 5e-324, 0, -1, 10**9, 10**10, 2**64, 10**30,
                          "x", "", True, [], {}, [1, 2], [0.0, 0.0, float("nan")], {"a": 1}, [{"a": 1}], [[0.1, 0.2]], None]
    if isinstance(old, dict):
        choices += [list(old.values()), [old], []]
    if isinstance(old, list):
        choices += [old[:-1], old + old[-1:], dict(enumerate(old)), {str(i): v for i, v in enumerate(old)}, old[0] if old else 0]
    if isinstance(old, (int, float)) and not isinstance(old, bool):
        choices += [old * 1e6, -old, old * 1e-9, str(old), [old]]
    return rng.choice(choices)


def mutate(rng: random.Random, d: dict[str, Any], n: int, min_depth: int = 1) -> dict[str, Any]:
    """`n` mutations of a scenario dict: keys deleted, renamed or added, values replaced (at
    key paths at least `min_depth` deep)."""
    d = json.loads(json.dumps(d))
    for _ in range(n):
        paths = [p for p in _paths(d) if len(p) >= min_depth]
        if not paths:
            break
        p = rng.choice(paths)
        parent = _get(d, p[:-1])
        op = rng.random()
        if op < 0.2 and isinstance(parent, dict):
            del parent[p[-1]]
        elif op < 0.27 and isinstance(parent, dict):
            parent[str(p[-1]) + rng.choice(["s", "_", "x"])] = parent.pop(p[-1])
        elif op < 0.32 and isinstance(parent, dict):
            parent[rng.choice(["faults", "colour", "segments", "radius", "sinusoid", "circle", "waypoints"])] = hostile(rng, None)
        else:
            parent[p[-1]] = hostile(rng, parent[p[-1]])
    return d


TOML_VALUES = ["nan", "inf", "-inf", "+nan", "1e308", "-1e308", "5e-324", "0", "-1", "1000000000", "10000000000", "18446744073709551616",
               '"x"', "true", "[]", "[1, 2]", "[0.0, 0.0, nan]", "{ a = 1 }", "[[0.1, 0.2]]", "[ {a = 1} ]", "1979-05-27", "0x10", "[", "= 3"]


def mutate_toml(rng: random.Random, text: str, n: int) -> str:
    """`n` line-level mutations of TOML text (values replaced, lines deleted or duplicated)."""
    lines = text.splitlines()
    for _ in range(n):
        idx = [i for i, ln in enumerate(lines) if "=" in ln and not ln.lstrip().startswith("#")]
        if not idx:
            break
        i = rng.choice(idx)
        op = rng.random()
        if op < 0.15:
            del lines[i]
        elif op < 0.22:
            lines.insert(i, lines[i])
        else:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {rng.choice(TOML_VALUES)}"
    return "\n".join(lines) + "\n"


def shortened(d: dict[str, Any]) -> dict[str, Any]:
    d = dict(d)
    d["duration"] = SHORT
    return d


KEY_PATH = re.compile(r"^scenario: [A-Za-z_][A-Za-z0-9_]*(\[\d+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?)*[:.]")


def names_key_path(message: str) -> bool:
    """Whether a scenario error starts with a key path (`scenario: obstacles[0].radius: ...`)."""
    return bool(KEY_PATH.match(message))


def run_scenario(sc: Any) -> Any:
    """Runs a validated scenario (at most 2000 ticks: a mutated duration may ask for 1e6)."""
    import continuum_nav as cn

    if sc.n_ticks > 2000:
        return sc.to_dict()
    return cn.simulate(sc, record=True)


