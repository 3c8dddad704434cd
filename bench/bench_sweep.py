"""Benchmark of ``mascot sweep`` (issue 9): cases per second, serial vs a dask LocalCluster, in one run.

    python bench/bench_sweep.py [--workers N] [--check-cases 400] [--sim-cases 200] [--t-final 5]
                                [--backend c|python] [--method rk4|rk45|rodas5p]

Two workloads, the two of issue 9's "done when":

1. check: a grid over network.leakage x network.learning_gain of the embedded paper
   example (Lemma 4 + Theorem 1 per case, ~10 ms each once imported),
   ``--check-cases`` cases (a square grid);
2. simulate: examples/sweeps/montecarlo.toml, the paper example with its 12
   disturbance phases drawn from U(0, 2 pi), ``--sim-cases`` cases of ``--t-final`` s
   with the C backend (the simulator compiled once for all cases; the summary's
   ``simulators_built`` is printed) or the python (CasADi RK4) backend.

Each workload runs serially in this process and on a LocalCluster of ``--workers``
processes (cluster start-up and the workers' first imports included), with fresh
output files, and the two tables are compared (all columns but wall_time). Two rates
per run: end to end (``run_sweep`` as ``mascot sweep`` calls it: the base design, the
cases, the run, the results table and the summary figure) and the run itself (the
summary's ``cases_per_second``: cluster start, cases, cluster close). ``--method``
replaces the simulate sweep's method (default: the example's, rodas5p).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from mascot.sweep import run_sweep


def _sweep(tmp: Path, name: str, text: str) -> Path:
    p = tmp / f"{name}.toml"
    p.write_text(text)
    return p


def _rows(path: str) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in pq.read_table(path).to_pylist()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=max(1, min(8, os.cpu_count() or 1)))
    ap.add_argument("--check-cases", type=int, default=400)
    ap.add_argument("--sim-cases", type=int, default=200)
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--backend", choices=("c", "python"), default="c")
    ap.add_argument("--method", choices=("rk4", "rk45", "rodas5p"), default=None)
    args = ap.parse_args()
    side = max(1, round(math.sqrt(args.check_cases)))
    check = f"""name = "bench-check"
[[vary]]
key = "network.leakage"
grid = {{ low = 0.5, high = 50.0, count = {side} }}
[[vary]]
key = "network.learning_gain"
grid = {{ low = 1.0, high = 100.0, count = {side} }}
"""
    examples = Path(__file__).resolve().parent.parent / "examples"
    sim = (examples / "sweeps" / "montecarlo.toml").read_text()
    base = json.dumps(str(examples / "jin2023_uav_phases.toml"))
    sim = sim.replace('base = "../jin2023_uav_phases.toml"', f"base = {base}")
    sim = sim.replace("samples = 200", f"samples = {args.sim_cases}")
    sim = sim.replace("t_final = 5.0", f"t_final = {args.t_final!r}")
    sim = sim.replace('backend = "c"', f'backend = "{args.backend}"')
    if args.method is not None:
        sim = sim.replace('method = "rodas5p"', f'method = "{args.method}"')
    if args.backend == "python":
        sim = sim.replace('method = "rodas5p"', 'method = "rk4"')
    print(f"mascot sweep benchmark: {os.cpu_count()} CPUs, LocalCluster of {args.workers} worker processes")
    with tempfile.TemporaryDirectory(prefix="mascot-bench-sweep-") as d:
        tmp = Path(d)
        for label, text in (("check", check), ("simulate", sim)):
            p = _sweep(tmp, label, text)
            res = {}
            for how in ("serial", "cluster"):
                out = tmp / f"{label}-{how}.parquet"
                t0 = time.perf_counter()
                s = run_sweep(p, out, serial=how == "serial", workers=args.workers)
                wall = time.perf_counter() - t0
                res[how] = (s, wall, out)
                print(f"  {label:8s} {how:7s}: {s['cases']:4d} cases in {wall:7.2f} s = {s['cases'] / wall:7.2f} "
                      f"cases/s end to end; the run itself {s['elapsed']:6.2f} s = {s['cases_per_second']:7.2f} "
                      f"cases/s ({s['failed']} failed, {s['simulators_built']} simulator build(s))", flush=True)
            same = _rows(str(res["serial"][2])) == _rows(str(res["cluster"][2]))
            print(f"  {label:8s} speed-up {res['serial'][1] / res['cluster'][1]:.2f}x; tables equal: {same}")
            if not same:
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
