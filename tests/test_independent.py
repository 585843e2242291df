"""The independent families (continuum_nav.bench.independent, issue #23): valid cases, a start and a
goal configuration clear of every sphere at every time, robots of every segment count, replayable
ids, the table's seed kept out of the tests, and a few runs through the runner."""

from __future__ import annotations

import json
from pathlib import Path

import continuum_nav as cn
import numpy as np
import pytest
from continuum_nav import _core
from continuum_nav.bench import INDEPENDENT_FAMILIES, generate, registry, run_cases
from continuum_nav.bench.case_ids import case_scenario, parse_case_id
from continuum_nav.bench.cli import parse_families
from continuum_nav.bench.independent import CLEAR_MARGIN, TABLE_SEED, draw_robot, independent_case
from continuum_nav.bench.sampling import case_rng
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
#: The seeds of these tests; none is the table's (checked below).
SEEDS = (31, 4242)
N = 12


@pytest.fixture(scope="module")
def cases() -> dict[str, list[dict]]:
    return {f: generate(f, N, SEEDS[1]) for f in INDEPENDENT_FAMILIES}


def _spheres(case: dict, times: np.ndarray) -> np.ndarray:
    return np.asarray(_core.spheres_at(case["obstacles"], times), dtype=float).reshape(-1, 4)


def test_the_group_is_registered_and_the_cli_selects_it():
    assert registry.GROUPS[-1] == "independent" and registry.GROUPS.index("independent") == registry.GROUPS.index("safety") + 1
    assert registry.names("independent") == INDEPENDENT_FAMILIES
    assert parse_families("independent") == list(INDEPENDENT_FAMILIES)
    assert set(INDEPENDENT_FAMILIES) <= set(parse_families("all"))
    for f in INDEPENDENT_FAMILIES:  # each case draws its own robot: --robot is refused
        with pytest.raises(ValueError, match="draw a robot per case"):
            generate(f, 1, SEEDS[0], robot={"segments": 3})


def test_the_tests_and_the_table_use_different_seeds():
    assert TABLE_SEED not in SEEDS
    assert load_script("benches/independent_table.py").arguments().parse_args([]).seed == TABLE_SEED
    # no other test names the table's seed
    named = [p.name for p in (ROOT / "tests").glob("test_*.py") if p.name != Path(__file__).name and str(TABLE_SEED) in p.read_text()]
    assert named == []
    assert f"seed, {TABLE_SEED}, is used by no test" in (ROOT / "docs" / "benchmark.md").read_text()


def test_cases_validate_with_the_start_clear(cases):
    for f, got in cases.items():
        assert [c["name"] for c in got] == [f"{f}-{SEEDS[1]}-{i:04d}" for i in range(N)]
        for c in got:
            robot = cn.Scenario.from_dict(c).robot()
            assert robot.n_segments == len(c["robot"]["segment"])
            assert c["obstacles"], c["name"]
            q0 = np.asarray(c["initial"]["q"], dtype=float)
            assert c["initial"]["q_estimate"] == c["initial"]["q"]
            assert float(_core.clearance(robot, q0, _spheres(c, np.zeros(1)))) >= CLEAR_MARGIN - 1e-9, c["name"]
            if f == "long-hold":  # the passing spheres wait still, clear of the start, until the hold
                start = min(o.get("start", 0.0) for o in c["obstacles"] if o.get("waypoints"))
                assert float(_core.clearance(robot, q0, _spheres(c, np.linspace(0.0, start, 9)))) >= CLEAR_MARGIN - 1e-9


def test_goal_configuration_is_the_drawn_tendon_state_and_clear(cases):
    # Replays the generator's draw for the first attempt of each case and checks that, where the
    # first draw was kept, the goal is that draw's tip and its body clears every sphere at every time.
    from continuum_nav.bench import independent as ind

    checked = 0
    for f, got in cases.items():
        for i, c in enumerate(got):
            rng = case_rng(f, SEEDS[1], i)
            spec = draw_robot(rng)
            if spec != c["robot"]:
                continue  # a later attempt was kept
            robot = cn.Scenario.from_dict(c).robot()
            body = ind._Body(robot)
            np.round(rng.uniform(ind.START_FRACTION * body.lo, ind.START_FRACTION * body.hi), 6)
            qg = ind._near_limits(rng, body) if f == "near-limits" else rng.uniform(ind.GOAL_FRACTION * body.lo, ind.GOAL_FRACTION * body.hi)
            qg = np.round(qg, 6)
            np.testing.assert_allclose(np.asarray(robot.tips(qg))[-1], c["goals"][0]["position"], atol=1e-6)
            assert np.all(qg >= body.lo) and np.all(qg <= body.hi)
            times = np.linspace(0.0, c["duration"], int(4 * c["duration"]) + 1)
            assert float(_core.clearance(robot, qg, _spheres(c, times))) >= CLEAR_MARGIN - 1e-9, c["name"]
            if f == "near-limits":  # one tendon per segment within 1-4 % of the range from a limit
                span = body.hi - body.lo
                inset = np.minimum(body.hi - qg, qg - body.lo) / span
                assert np.all(inset.reshape(-1, 3).min(axis=1) <= 0.04 + 1e-6), c["name"]
            checked += 1
    assert checked >= 20


def test_robots_vary_in_segment_count_and_parameters():
    counts, lengths, offsets = set(), [], []
    for i in range(60):
        spec = draw_robot(case_rng("random-robots", SEEDS[0], i))
        counts.add(len(spec["segment"]))
        for s in spec["segment"]:
            lengths.append(s["length"])
            offsets.append(s["tendon_offset"] / s["radius"])
            assert s["tendon_min"] < 0 < s["tendon_max"] <= 0.3 * s["length"] + 1e-9
            assert s["tendon_offset"] < s["radius"]
        radii = [s["radius"] for s in spec["segment"]]
        assert radii == sorted(radii, reverse=True)
    assert counts == {2, 3, 4, 5, 6}
    assert 0.05 <= min(lengths) < 0.07 and 0.18 < max(lengths) <= 0.2
    assert min(offsets) >= 0.45 - 1e-3 and max(offsets) <= 0.9 + 1e-3


def test_families_differ_as_documented(cases):
    clouds = cases["random-clouds"]
    assert all(c["sensor"]["obstacle_model"] == "points" for c in clouds)
    assert all(c["sensor"]["obstacle_model"] == "spheres" for c in cases["random-robots"])
    assert all(1 <= len(c["obstacles"]) <= 8 for c in cases["random-robots"])
    assert all(1 <= len(c["obstacles"]) <= 4 for c in cases["near-base"])
    for c in cases["long-hold"]:
        moving = [o for o in c["obstacles"] if o.get("waypoints")]
        assert 1 <= len(moving) <= 3 and c["stop_at_goal"] is False and c["duration"] >= 60.0
        assert all(o["start"] >= c["duration"] - 60.0 - 1e-6 for o in moving)
    for c in cases["near-base"]:  # every sphere beside the first segment (within its length of the base)
        seg = c["robot"]["segment"][0]
        for o in c["obstacles"]:
            reach = seg["length"] + seg["tendon_max"] + seg["radius"] + o["radius"] + 0.03
            assert np.linalg.norm(o["center"]) <= reach + 1e-6, c["name"]


def test_case_ids_replay(cases):
    for f, got in cases.items():
        for i in (0, N - 1):
            cid = got[i]["name"]
            assert parse_case_id(cid) == (f, SEEDS[1], i)
            assert case_scenario(cid) == got[i]
            assert independent_case(f, SEEDS[1], i) == got[i]
    assert generate("random-robots", 3, SEEDS[0]) != generate("random-robots", 3, SEEDS[1])


def test_a_few_cases_run_through_the_runner():
    few = [c for f in INDEPENDENT_FAMILIES for c in generate(f, 1, SEEDS[0])]
    rows = run_cases(few, ["guarded"], workers=1)
    assert [r["case"] for r in rows] == sorted(c["name"] for c in few)
    for r in rows:
        assert r["error"] is None, r
        assert r["family"] in INDEPENDENT_FAMILIES
        assert r["success"] == (bool(r["held"]) and not r["collided"])
        assert r["ticks"] > 0
    long = next(r for r in rows if r["family"] == "long-hold")
    assert long["ticks"] >= 6000  # the 60 s hold runs to its end (the run does not stop at the goal)


def test_the_cli_runs_the_group(bench_app, tmp_path):
    from typer.testing import CliRunner

    out = tmp_path / "b"
    res = CliRunner().invoke(bench_app, ["bench", "--family", "independent", "--n", "1", "--seed", str(SEEDS[0]), "--methods", "none",
                                   "--workers", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    assert {s["family"] for s in doc["summary"]} == {*INDEPENDENT_FAMILIES, "all"}


def test_the_table_counts_feasible_cases_apart():
    mod = load_script("benches/independent_table.py")
    fams = ("random-robots", "long-hold")

    def row(case, label, success, reached=True, collided=False):
        return {"case": case, "family": case.rsplit("-", 2)[0], "label": label, "success": success, "reached": reached,
                "held": success or not reached, "collided": collided, "error": None}

    rows, verdicts = [], {}
    for i, (feasible, ok) in enumerate([(True, True), (True, False), (False, True)]):
        name = f"random-robots-1-{i:04d}"
        verdicts[name] = (feasible, "", feasible and i != 0)
        for label, _ in mod.VARIANTS:
            rows.append(row(name, label, ok, reached=ok))
    verdicts["long-hold-1-0000"] = (None, "moving obstacles or shapes", None)
    for label, _ in mod.VARIANTS:
        rows.append(row("long-hold-1-0000", label, False, collided=True))
    body, met = mod.table(rows, verdicts, fams)
    lines = {tuple(c.strip() for c in ln.strip("|").split("|"))[:2]: [c.strip() for c in ln.strip("|").split("|")] for ln in body.splitlines()[2:]}
    g = lines[("`random-robots`", "guarded")]
    assert g[2:] == ["3", "3", "2/3", "2/3", "1/2", "0/3", "1/3", "0/3", "0/3", "1/3", "0/1"]
    h = lines[("`long-hold`", "guarded")]
    assert h[3] == "not judged" and h[6] == "not judged" and h[7] == "1/1" and h[11:] == ["not judged", "not judged"]
    a = lines[("all", "guarded")]
    assert a[2:8] == ["4", "3", "2/3", "2/4", "1/2", "1/4"]
    assert met == []  # 1/2 of the feasible cases is below the bar
    verdicts["random-robots-1-0001"] = (False, "", False)
    assert mod.table(rows, verdicts, fams)[1] == ["random-robots"]


def test_the_committed_block_has_every_family_and_method_at_the_tables_seed():
    from continuum_nav.bench.blocks import PAGES, read_block

    mod = load_script("benches/independent_table.py")
    (page,) = PAGES["independent-table"]
    body = read_block((ROOT / page).read_text(), mod.BEGIN, mod.END, where=page)
    assert f"at seed {TABLE_SEED} " in body
    n = int(body.split(" cases per family")[0])
    rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in body.splitlines() if ln.startswith("| ") and not ln.startswith("| family")]
    assert {(r[0], r[1]) for r in rows} == {(name, label) for name in [f"`{f}`" for f in INDEPENDENT_FAMILIES] + ["all"] for label, _ in mod.VARIANTS}
    for r in rows:
        cases = int(r[2])
        assert cases == (n * len(INDEPENDENT_FAMILIES) if r[0] == "all" else n)
        ok, total = map(int, r[5].split("/"))
        assert total == cases and ok <= cases
        if r[3] != "not judged":
            feasible, judged = map(int, r[4].split("/"))
            ok_f, feasible_again = map(int, r[6].split("/")) if feasible else (0, 0)
            assert judged == int(r[3]) <= cases and feasible_again == feasible and ok_f <= min(ok, feasible)
        else:
            assert r[0] == "`long-hold`"  # moving worlds only are not judged


def test_robot_files_leave_the_group_out(tmp_path):
    from continuum_nav.bench.cli import family_cases

    robot = tmp_path / "arm.toml"
    robot.write_text("[robot]\nsegments = 3\nlength = 0.12\n")
    with pytest.raises(ValueError, match="random-robots.*draw a robot per case"):
        family_cases("random-robots", 1, SEEDS[0], robot)
    with pytest.raises(ValueError, match="no family left"):
        family_cases("independent", 1, SEEDS[0], robot)
    notes: list[str] = []
    families, got, _ = family_cases("trap,independent", 1, SEEDS[0], robot, note=notes.append)
    assert families == ["trap"] and len(got) == 1 and all(f in notes[0] for f in INDEPENDENT_FAMILIES)
