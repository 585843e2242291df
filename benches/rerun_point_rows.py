"""Reruns committed benchmark rows of one family and reports which differ from the committed
cases.parquet (used to check which fault-free rows the point-cloud index changes).

Run: python benches/rerun_point_rows.py SUITE FAMILY N METHODS
     e.g. python benches/rerun_point_rows.py chapter point-cloud 200 guarded
"""
import math
import sys

import pyarrow.parquet as pq
sys.path.insert(0, "benches")
import bench_tables
from continuum_nav.bench import generate
from continuum_nav.bench.runner import run_case
suite, family, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
methods = sys.argv[4].split(",")
folder = "bench" if suite == "chapter" else "bench-hard"
variants = bench_tables.VARIANTS if suite == "chapter" else bench_tables.HARD_VARIANTS
rows = pq.read_table(f"docs/{folder}/cases.parquet").to_pylist()
idx = {(r["case"], r["method"], r["profile"]): r for r in rows}
same = diff = 0
for case in generate(family, n, 0):
    for label, overrides, ms in variants:
        c = {**case, "navigator": {**case.get("navigator", {}), **overrides}}
        for m in ms:
            if m not in methods: continue
            want = idx[(case["name"], m, label)]
            got = run_case(c, m)
            keys = ("collided", "reached", "success", "ticks", "min_clearance", "clearance_p50", "path_length", "final_tip_error")
            d = [k for k in keys if got[k] != want[k] and not (isinstance(got[k], float) and math.isnan(got[k]) and math.isnan(want[k]))]
            if d:
                diff += 1
                print("DIFF", case["name"], m, label, [(k, want[k], got[k]) for k in d])
            else:
                same += 1
print(f"{family}: identical {same}/{same+diff}")
