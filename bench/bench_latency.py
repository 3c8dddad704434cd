"""Wall time of the user-facing commands on the paper example, against their budgets (not a test).

Every command runs as a user runs it: ``python -m mascot ...`` in a fresh subprocess
(interpreter start-up and imports included), on the embedded default design (the
paper's Section IV example), in a temporary folder. Budgets (issue 16, a 2-core machine
with a C compiler): ``mascot report`` ≤ 10 s with a warm build cache and ≤ 20 s from an
empty one (``MASCOT_CACHE`` pointed at a new temporary folder), ``mascot simulate`` ≤ 5 s
(warm cache), ``mascot check`` ≤ 1.5 s, each ``--help`` ≤ 0.5 s. Each figure is the best
of ``--repeat`` runs (the cold report: one run per repeat, each with its own empty cache);
the 1-minute load average is printed before and after every row, since other jobs on a
shared machine inflate every time (read a row measured under load as an upper bound).
``--baseline`` also times the commands as they ran before ``--backend auto`` (``--backend
python``), for the ratio.

    python bench/bench_latency.py [--repeat 3] [--quick] [--baseline] [--json FILE]

``--quick``: one repeat and no cold report.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BUDGETS = {"report (warm cache)": 10.0, "report (empty cache)": 20.0, "simulate": 5.0, "check": 1.5, "--help": 0.5}
COMMANDS = ("check", "simulate", "report", "refute", "synth", "codegen", "sweep")


def load() -> float:
    """The 1-minute load average."""
    return os.getloadavg()[0]


def run(args: list[str], cwd: Path, env: dict[str, str] | None = None, ok: tuple[int, ...] = (0, 1)) -> float:
    """Wall time of ``python -m mascot *args`` in a fresh process; fails on an unexpected exit code."""
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "mascot", *args], cwd=cwd, capture_output=True, text=True,
                       env={**os.environ, **(env or {})})
    wall = time.perf_counter() - t
    if p.returncode not in ok:
        raise SystemExit(f"mascot {' '.join(args)} exited {p.returncode}: {p.stderr.strip()[-2000:]}")
    return wall


def best(name: str, make_args, repeat: int, cwd: Path, env_for=None, ok=(0, 1)) -> dict:
    """The best of ``repeat`` runs of ``make_args(i)``; loads before and after."""
    before, times = load(), []
    for i in range(repeat):
        env = env_for(i) if env_for else None
        times.append(run(make_args(i), cwd, env, ok))
    return {"name": name, "seconds": min(times), "all": times, "load_before": before, "load_after": load()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one repeat, no cold report")
    ap.add_argument("--baseline", action="store_true", help="also time --backend python (the old default)")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    from mascot.codegen.toolchain import have_compiler

    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, C compiler: {have_compiler()}, "
          f"load average {load():.2f} at the start")
    rows = []
    with tempfile.TemporaryDirectory(prefix="mascot-bench-latency-") as tmp:
        cwd = Path(tmp)
        run(["report", "-o", "warmup.pdf", "--force"], cwd)  # fills the build cache: the warm rows below
        for cmd in (None, *COMMANDS):
            rows.append(best(f"{cmd or 'mascot'} --help", lambda i, c=cmd: [*([c] if c else []), "--help"],
                             repeat, cwd, ok=(0,)))
        rows.append(best("check", lambda i: ["check"], repeat, cwd))
        rows.append(best("simulate", lambda i: ["simulate", "--out", f"sim{i}"], repeat, cwd))
        rows.append(best("report (warm cache)", lambda i: ["report", "-o", "warm.pdf", "--force"], repeat, cwd))
        if not args.quick:
            rows.append(best("report (empty cache)", lambda i: ["report", "-o", "cold.pdf", "--force"], repeat, cwd,
                             env_for=lambda i: {"MASCOT_CACHE": tempfile.mkdtemp(prefix=f"cold{i}-", dir=tmp)}))
        if args.baseline:
            rows.append(best("simulate --backend python", lambda i: ["simulate", "--backend", "python", "--out",
                                                                     f"simpy{i}"], repeat, cwd))
            rows.append(best("report --backend python", lambda i: ["report", "--backend", "python", "-o", "py.pdf",
                                                                   "--force"], repeat, cwd))
    print(f"\n{'command':<30} {'measured s':>10} {'budget s':>9} {'':>5} {'load before/after':>18}  runs")
    for r in rows:
        budget = BUDGETS.get("--help" if r["name"].endswith("--help") else r["name"])
        r["budget"] = budget
        r["within"] = None if budget is None else r["seconds"] <= budget
        mark = "" if budget is None else ("ok" if r["within"] else "OVER")
        print(f"{r['name']:<30} {r['seconds']:>10.2f} {'' if budget is None else f'{budget:.1f}':>9} {mark:>5} "
              f"{r['load_before']:>8.2f} / {r['load_after']:<7.2f}  " + ", ".join(f"{t:.2f}" for t in r["all"]))
    names = {r["name"]: r["seconds"] for r in rows}
    for new, old in (("simulate", "simulate --backend python"), ("report (warm cache)", "report --backend python")):
        if new in names and old in names:
            print(f"{old} / {new}: {names[old] / names[new]:.2f}x")
    print(f"\nload average {load():.2f} at the end; budgets hold on an idle 2-core machine only if every "
          "row says ok at a load near 0")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
