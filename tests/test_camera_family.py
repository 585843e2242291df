"""The depth-camera benchmark family and its table: cases are reproducible, feasible and sensed
only by the camera; the camera's cloud is what the navigator avoids; the committed
``camera-table`` block of docs/point-clouds.md is well formed."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav.bench import ALL_FAMILIES, generate
from continuum_nav.bench.camera import CAMERA_FAMILIES, without_camera
from continuum_nav.bench.blocks import PAGES
from continuum_nav.bench.hard import LINE_MARGIN
from continuum_nav.bench.case_ids import case_scenario
from continuum_nav.bench.runner import run_case
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


ct = load_script("benches/camera_table.py")


def test_family_is_registered_reproducible_and_camera_only():
    assert "depth-camera" in ALL_FAMILIES and CAMERA_FAMILIES == ("depth-camera", "camera-hidden", "camera-moving", "camera-two")
    a = generate("depth-camera", 6, 3)
    assert a == generate("depth-camera", 6, 3)
    assert a[:2] == generate("depth-camera", 2, 3)
    for c in a:
        assert case_scenario(c["name"]) == c
        sc = cn.Scenario.from_dict(c).to_dict()
        assert sc["sensor"]["camera"]["width"] == 160
        assert 2 <= len(c["obstacles"]) <= 4
        assert "camera" not in without_camera(c)["sensor"]
    with pytest.raises(ValueError, match="duration"):
        generate("depth-camera", 1, 0, duration=5.0)


def test_cases_start_clear_and_are_reached_with_whole_spheres():
    robot = cn._core.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
    for c in generate("depth-camera", 4, 0):
        spheres = np.array([[*o["center"], o["radius"]] for o in c["obstacles"]])
        assert float(cn._core.clearance(robot, np.zeros(9), spheres, 20, refine=False)) >= LINE_MARGIN
        assert run_case(without_camera(c), "guarded")["success"]


def test_the_navigator_avoids_what_the_camera_sees():
    cases = generate("depth-camera", 24, 0)
    guarded = sum(run_case(c, "guarded")["collided"] for c in cases)
    blind = sum(run_case(c, "none")["collided"] for c in cases)
    # Without avoidance the same cases collide more often than with the camera's cloud.
    assert guarded < blind, (guarded, blind)


def _blocks(text: str) -> list[str]:
    return re.findall(re.escape(ct.BEGIN) + r"\n(.*?)" + re.escape(ct.END), text, re.S)


@pytest.mark.parametrize("path", PAGES["camera-table"])
def test_committed_block_is_well_formed(path):
    blocks = _blocks((ROOT / path).read_text())
    assert len(blocks) == 1, f"{path}: expected one camera-table block"
    block = blocks[0]
    m = re.search(r"family, (\d+) cases \(seed (\d+)\).*`python benches/camera_table.py --n (\d+) --seed (\d+) --workers \d+`", block)
    assert m and m.group(1) == m.group(3) and m.group(2) == m.group(4), block
    n = int(m.group(1))
    rows = [line for line in block.splitlines() if line.startswith("| ") and not line.startswith("| obstacle sensor")]
    assert len(rows) == len(ct.VARIANTS)
    for row, (label, _sensor, method) in zip(rows, ct.VARIANTS):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[:2] == [label, method]
        for k in (cells[2], cells[3], cells[6]):
            got, of = k.split("/")
            assert int(of) == n and 0 <= int(got) <= n
        float(cells[4]), float(cells[5])
    assert _blocks((ROOT / "README.md").read_text()) == []  # the README points to the docs page


def test_table_of_a_small_run_has_one_line_per_variant():
    cases = generate("depth-camera", 1, 0)
    rows = [ct.run_one((c, s, m)) for _l, s, m in ct.VARIANTS for c in cases]
    text = ct.block(rows, 1, 0, 1, 0.5)
    assert len(_blocks(f"{ct.BEGIN}\n{text}{ct.END}")) == 1
    assert text.count("/1 |") == 3 * len(ct.VARIANTS)


def test_the_new_camera_families_are_reproducible_and_sensed_as_stated():
    from continuum_nav.bench.camera import with_map

    for fam in CAMERA_FAMILIES[1:]:
        assert fam in ALL_FAMILIES
        a = generate(fam, 3, 1)
        assert a == generate(fam, 3, 1)
        for c in a:
            assert case_scenario(c["name"]) == c
            cam = c["sensor"]["camera"]
            assert cam["width"] == 160 and cam["noise"] == 5e-4
            assert ("cameras" in c["sensor"]) == (fam == "camera-two")
            assert not {"camera", "cameras", "map"} & set(without_camera(c)["sensor"])
            assert "cameras" not in with_map(c, False)["sensor"] and with_map(c, False)["sensor"]["map"]["enabled"] is False
            assert with_map(c)["sensor"]["map"]["enabled"] is True
            cn.Scenario.from_dict(with_map(c))
    moving = [o for c in generate("camera-moving", 6, 0) for o in c["obstacles"]]
    assert moving and all(0.005 <= o["speed"] <= 0.05 and len(o["waypoints"]) == 1 for o in moving)
    assert all(c["sensor"]["map"] == {"enabled": True} for c in generate("camera-two", 2, 0))


# camera-hidden, seed 7 (a tuning seed), cases 34 and 49: with the raw frame the run collides, with
# the map it neither collides nor misses the goal. (Cases 11 and 19 served here until the start
# held still for obstacles whose approach is not sensed: their raw runs collided through the
# start's retreat from spheres whose velocity was not yet known, and no longer collide.)
@pytest.mark.parametrize("i", [34, 49])
def test_the_map_remembers_what_the_body_hides(i):
    from continuum_nav.bench.camera import with_map

    case = generate("camera-hidden", i + 1, 7)[i]
    raw = run_case(with_map(case, False), "guarded")
    mapped = run_case(with_map(case), "guarded")
    assert raw["error"] is None and mapped["error"] is None
    assert raw["collided"], raw
    assert not mapped["collided"] and mapped["success"], mapped
    assert run_case(without_camera(case), "guarded")["success"]


def test_a_small_run_with_the_map_has_its_line():
    cases = generate("camera-two", 1, 0)
    variants = (ct.MAP_VARIANT, *ct.VARIANTS)
    rows = [ct.run_one((c, s, m)) for _l, s, m in variants for c in cases]
    text = ct.block(rows, 1, 0, 1, 0.5, "camera-two", variants)
    assert "`camera-two` family" in text and "--family camera-two --with-map`" in text
    assert text.count("/1 |") == 3 * len(variants)
    assert "| depth camera + map | guarded |" in text
