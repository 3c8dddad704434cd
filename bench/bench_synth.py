"""Time `mascot synth` for N = 4, 100, 1000 identical agents (not a test).

The designs are the paper's Section IV example with N copies of agent 1 on a ring graph,
every agent pinned (h_i = 1, so λ_max(Δ) = 1/λ_min(L + I) = 1 and C1 holds for every N;
with one pinned agent λ_max(Δ) grows like N² and C1 fails at N = 1000), built in memory. Timed: ``synth_constants`` (the constants; the paper's
gains have none, so this includes the certificate) and ``synth --gains`` without writing
(``synth_gains``, then ``synth_constants`` on the edited design). Loading is not timed.
One warm-up run compiles the cvxpy problems first; each time is the best of ``--repeat``.

    /tmp/venv/bin/python bench/bench_synth.py [--sizes 4 100 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
import tomllib

import numpy as np
import tomli_w

from mascot.design.writer import apply_edits
from mascot.design.loader import default_design_text, loads_design
from mascot.verify.synth.constants import synth_constants
from mascot.verify.synth.gains import synth_gains


def ring_document(N: int) -> dict:
    doc = tomllib.loads(default_design_text())
    A = np.zeros((N, N), dtype=int)
    for i in range(N):
        A[i, (i + 1) % N] = A[(i + 1) % N, i] = 1
    doc["name"] = f"ring-{N}"
    doc["system"]["agents"] = N
    doc["graph"] = {"adjacency": A.tolist(), "pinning": [1] * N}
    doc["agents"] = [dict(doc["agents"][0]) for _ in range(N)]
    doc.pop("claims", None)
    return doc


def constants(design):
    return synth_constants(design)


def edited(design, doc):
    return loads_design(tomli_w.dumps(apply_edits(doc, synth_gains(design).edits)))


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 100, 1000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    designs = {}
    for N in args.sizes:
        t = time.perf_counter()
        doc = ring_document(N)
        designs[N] = (loads_design(tomli_w.dumps(doc)), doc)
        print(f"loaded N = {N} in {time.perf_counter() - t:.2f} s (not timed below)")
    d4 = loads_design(tomli_w.dumps(ring_document(4)))
    t = time.perf_counter()
    constants(edited(d4, ring_document(4)))
    print(f"warm-up (compiles the cvxpy problems): {time.perf_counter() - t:.2f} s")
    rows = []
    for N, (d, doc) in designs.items():
        new = edited(d, doc)
        tc = best(lambda: constants(d), args.repeat)
        tg = best(lambda: synth_gains(d), args.repeat)
        te = best(lambda: constants(new), args.repeat)
        r = constants(d)
        rows.append((N, tc, tg, te, r.distinct_blocks, r.solves))
    b = rows[0]
    print(f"\n{'N':>6} {'constants s':>12} {'ratio':>6} {'gain search s':>14} {'ratio':>6} "
          f"{'constants (new gains) s':>24} {'ratio':>6} {'blocks':>7} {'SDPs':>5}")
    for N, tc, tg, te, blocks, solves in rows:
        print(f"{N:>6} {tc:>12.4f} {tc / b[1]:>6.2f} {tg:>14.4f} {tg / b[2]:>6.2f} {te:>24.4f} {te / b[3]:>6.2f} "
              f"{blocks:>7} {solves:>5}")
    print(f"\nratios are to N = {rows[0][0]}; the per-agent work left is numpy (grouping agents, "
          "the graph spectrum, writing constants per agent)")


if __name__ == "__main__":
    main()
