"""The README's "Measured" block: the headline counts of the generated tables in the
documentation, copied from those blocks (each written by its own script, named beside it), so
that the README and the docs never disagree. Run after regenerating any of them:
``python benches/readme_summary.py`` (``--dry``: print, write nothing). Nothing is run here.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- readme-summary:begin -->", "<!-- readme-summary:end -->"

#: The faults the issue's goal targets name (docs/faults.md), in the order the sentence gives them.
FAULTS = ("actuator-lag", "rate-saturation", "latency-5", "stuck-tendon", "biased-sensor")


def block_of(name: str, root: Path = ROOT) -> str:
    """The text of generated block ``name`` (a key of ``continuum_nav.bench.blocks.PAGES``)."""
    from continuum_nav.bench.blocks import PAGES, read_block

    path = root / PAGES[name][0]
    text = path.read_text()
    begin, end = (f"<!-- {name}:begin -->", f"<!-- {name}:end -->")
    if begin not in text:
        begin, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    return read_block(text, begin, end, where=str(path.relative_to(root)))


def tables(text: str) -> list[list[dict[str, str]]]:
    """Every markdown table of ``text`` as rows keyed by its header (cells stripped, ``**`` and
    backticks dropped)."""
    out: list[list[dict[str, str]]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and re.fullmatch(r"\|[\s:|-]+\|?", lines[i + 1].strip()):
            head = _cells(lines[i])
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(dict(zip(head, _cells(lines[i]))))
                i += 1
            out.append(rows)
        else:
            i += 1
    return out


def _cells(line: str) -> list[str]:
    return [c.strip().replace("**", "").replace("`", "") for c in line.strip().strip("|").split("|")]


def row(rows: list[dict[str, str]], where: str, **match: str) -> dict[str, str]:
    """The one row of ``rows`` whose columns equal ``match``.

    Raises:
        KeyError: none or several (``where`` names the table).
    """
    got = [r for r in rows if all(r.get(k) == v for k, v in match.items())]
    if len(got) != 1:
        raise KeyError(f"{where}: expected one row with {match}, found {len(got)}")
    return got[0]


def summary(root: Path = ROOT) -> str:
    """The block (without the markers)."""
    lines: list[str] = []
    bench = block_of("bench-table", root)
    b = tables(bench)[0]
    hard = block_of("hard-table", root)
    h = tables(hard)[0]
    g = row(b, "bench-table", family="all", method="guarded")
    gh = row(h, "hard-table", family="all", method="guarded")
    oracle = block_of("oracle-table", root)
    o = row(tables(oracle)[0], "oracle-table", family="all")
    lines.append(
        f"- Goals, default navigator ([docs/benchmark.md](docs/benchmark.md)): the chapter's six families {g['successes']} reached and held, "
        f"{g['collisions']} collisions; the nine hard families {gh['successes']}, {gh['collisions']}; among the cases an "
        f"offline planner (OMPL RRT-Connect, 1 s) finds feasible {o['guarded: all / feasible'].split(' / ')[1]}; estimator and "
        f"navigator {g['us/tick']} us per tick (mean over the chapter families' runs, on that loaded VM)."
    )
    ind = block_of("independent-table", root)
    it = tables(ind)[0]
    gi = row(it, "independent-table", family="all", method="guarded")
    per = [r for r in it if r["method"] == "guarded" and r["family"] != "all"]
    fam = "; ".join(f"{r['family']} {r['success, feasible']}" if r["success, feasible"] != "not judged" else f"{r['family']} {r['success, all']} (not judged: of all)"
                    for r in per)
    lines.append(
        f"- Families from outside the project's tuning (random robots of 2-6 segments and other sizes): {gi['success, all']} reached and held, "
        f"{gi['success, feasible']} of the planner-feasible, {gi['collisions']} collisions (per family, of the feasible: {fam})."
    )
    faults = tables(block_of("fault-table", root))[0]
    fr = {r["fault"]: r for r in faults}
    coll = sum(int(r["collisions"].split("/")[0]) for r in faults)
    runs = sum(int(r["collisions"].split("/")[1]) for r in faults)
    goals = ", ".join(f"{f} {fr[f]['goals reached']}" for f in FAULTS)
    named = ", ".join(f"{f} {fr[f]['named where it showed']}" for f in ("stuck-tendon", "biased-sensor"))
    lines.append(
        f"- Faults ([docs/faults.md](docs/faults.md), one per case): {coll}/{runs} runs collide over the {len(faults)} rows (fault-free included); goals {goals}; "
        f"the fault named where it showed: {named}."
    )
    est = tables(block_of("estimator-table", root))[0]
    e = {(r["motion"], r["gate"]): r for r in est if r["estimator"] == "multistage"}
    s, m = e[("still", "gate on (default)")], e[("moving", "gate on (default)")]
    lines.append(
        f"- Estimation from a straight initial estimate ([docs/estimation.md](docs/estimation.md)): the multistage EKF ends > 5 mm off on {s['ends > 5 mm off']} "
        f"still and {m['ends > 5 mm off']} moving random bent poses; ready after {s['ready median [s]']} s median "
        f"({s['p90 [s]']} s p90) still, {m['ready median [s]']} s ({m['p90 [s]']} s) moving."
    )
    safety = tables(block_of("safety-table", root))[0]
    inside = [r for r in safety if r["variant"] == "default" and r["family"] != "intruder-base"]
    base = row(safety, "safety-table", family="intruder-base", variant="default")
    lines.append(
        "- Safety ([docs/safety.md](docs/safety.md), a sphere driven at the still body within the speed bound): collisions "
        + ", ".join(f"{r['family']} {r['collisions']}" for r in inside)
        + f"; by the base, outside the retreat capacity, {base['collisions']} (flagged infeasible on {base['runs with infeasible rows']})."
    )
    cmap = tables(block_of("camera-map-table", root))[0]

    def camera_family(f: str) -> str:
        with_map = row(cmap, "camera-map-table", family=f, **{"obstacle sensor": "depth camera + map"})
        spheres = row(cmap, "camera-map-table", family=f, **{"obstacle sensor": "whole spheres"})
        return f"{f} {with_map['successes']} goals, {with_map['collisions']} collisions (whole spheres {spheres['successes']})"

    fams = list(dict.fromkeys(r["family"] for r in cmap))
    lines.append(
        "- Depth camera with the camera map ([docs/point-clouds.md](docs/point-clouds.md)): " + "; ".join(camera_family(f) for f in fams) + "."
    )
    rod = block_of("rod-table", root)
    rt = tables(rod)[0]
    rs, rc = row(rt, "rod-table", family="all", plant="cosserat-static"), row(rt, "rod-table", family="all", plant="constant-curvature")
    lines.append(
        f"- On the quasi-static Cosserat rod, settings as shipped ([docs/physics.md](docs/physics.md)): {rs['n']} runs, {rs['collisions']} collisions, "
        f"{rs['reached and held']} reached and held (constant-curvature plant on the same cases: {rc['collisions']}, {rc['reached and held']}); "
        f"tip RMSE median / p90 / worst {rs['tip RMSE median / p90 / worst [mm]']} mm; plant {rs['plant [us/tick]']} us per tick "
        f"beside the controller's {rs['controller [us/tick]']}."
    )
    head = (
        "Headline counts of the generated tables in the documentation, copied from their blocks by "
        "`python benches/readme_summary.py` (each block names the script that regenerates it; measured on the "
        "project's shared 2-core VM). Every count is k/n."
    )
    return head + "\n\n" + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from continuum_nav.bench.blocks import publish

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dry", action="store_true", help="print the block, write nothing")
    a = ap.parse_args(argv)
    publish("readme-summary", summary(ROOT), BEGIN, END, ROOT, dry=a.dry)
    return 0


if __name__ == "__main__":
    sys.exit(main())
