"""benches/camera_map_table.py: its verdict per family is derived from the counts, and the committed
``camera-map-table`` block of docs/point-clouds.md agrees with its own rows."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from continuum_nav.bench.blocks import PAGES, read_block
from continuum_nav.bench.camera import CAMERA_FAMILIES
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


mt = load_script("benches/camera_map_table.py")


def _rows(sensor: str, successes: int, collisions: int, n: int) -> list[dict]:
    return [{"case": f"c{i}", "sensor": sensor, "method": "guarded", "success": i < successes, "collided": i >= n - collisions,
             "min_clearance": 0.001 * i, "error": None} for i in range(n)]


@pytest.mark.parametrize(("m", "s", "verdict"), [(49, 50, "within"), (48, 50, "not within"), (50, 49, "within"), (50, 50, "within")])
def test_the_verdict_comes_from_the_counts(m, s, verdict):
    # Of 50 cases one is 2 points: 49 against 50 is within, 48 against 50 is not.
    n = 50
    rows = _rows("map", m, 0, n) + _rows("spheres", s, 1, n)
    line = mt.gap_line("fam", rows, n)
    assert f"with the map {m}/{n} goals against {s}/{n}" in line
    assert f", {verdict} 2)" in line and "collisions 0/50 with the map, 1/50 with whole spheres" in line


@pytest.mark.parametrize("path", PAGES["camera-map-table"])
def test_committed_block_agrees_with_its_rows(path):
    block = read_block((ROOT / path).read_text(), mt.BEGIN, mt.END, where=path)
    m = re.search(r"Every camera family, (\d+) cases each \(seed (\d+)\).*`python benches/camera_map_table.py --n (\d+) --seed (\d+)", block)
    assert m and m.group(1) == m.group(3) and m.group(2) == m.group(4), block
    n = int(m.group(1))
    for family in CAMERA_FAMILIES:
        got = {}
        for label, sensor, _ in mt.VARIANTS:
            row = re.search(rf"^\| {re.escape(family)} \| {re.escape(label)} \| guarded \| (\d+)/{n} \| (\d+)/{n} \|", block, re.M)
            assert row, f"{family}: no row for {label}"
            got[sensor] = (int(row.group(1)), int(row.group(2)))
        (ms, mc), (ss, sc) = got["map"], got["spheres"]
        gap = 100.0 * (ss - ms) / n
        verdict = "within" if gap <= mt.WITHIN_POINTS else "not within"
        assert (f"- `{family}`: with the map {ms}/{n} goals against {ss}/{n} with whole spheres ({gap:+.1f} points behind, "
                f"{verdict} 2); collisions {mc}/{n} with the map, {sc}/{n} with whole spheres.") in block
