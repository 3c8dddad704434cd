"""Scale benchmark (issue 7): check and simulation cost against the number of agents N.

    python bench/bench_scale.py [--quick]

Every design is examples/uav_ring1000.toml (the paper's quadrotor attitude model and
Table 1's gains on a ring, generated graph, ``[agents_default]``) with ``agents = N``
and, as there, ONE pinned agent (agent 1, h_1 = 1). Every figure is printed beside its
ratio to the N = 4 baseline measured in the same run.

1. ``check`` (load_design + mascot.verify.check.check_design) for N = 4, 10, 100, 1000
   identical agents, and for heterogeneous agents (N = 10, 100, 1000: every agent its own
   ``controller.C = [100 + i/N, 200]`` and initial state, via ``[[agents]]`` entries
   with ``index``), time and time / N.
2. Simulation cost per agent-step, short horizon (0.01 s, --quick 0.005 s) at h = 1e-4:
   the python backend (build_closed_loop + simulate, RK4) and the C backend
   (simulate_c once, then the compiled mascot_sim alone via run_simulator, best of 3:
   the per-agent-step and ns/op figures); build / compile time separately; the generated RHS's operation
   count (bench_codegen.py's count: CasADi instructions other than inputs, outputs and
   constants, over the leader and every agent's controller and plant) and ns per
   operation (C: run time / (steps x (4 RHS + 13 per state)) operations).
3. Headline: N = 1000, 1 s at h = 1e-4, C backend: generation + compile + run (first
   run, fresh cache) and the cached run; target under 60 s (--quick: 0.1 s horizon).
4. Through the command line, as a user runs it (issue 20): ``python -m mascot simulate
   examples/uav_ring1000.toml --backend c`` (its 1 s horizon; warm build cache, a second
   run after a first that fills it), ``mascot report`` of the same design and ``mascot
   check``, each in a fresh subprocess: wall time against the budgets (30 s, 60 s, 5 s),
   the peak resident memory of the process tree (sampled every 0.1 s from /proc, the sum
   over the command and its children) against 1.5 GB, and the number of files written.

5. Both cores (issue 32, ``--threads`` alone): the compiled RK4 and rk45 at 1 and 2 threads (``mascot_sim -t``)
   for N = 20, 100, 1000 over 1000/N x 0.5 s, alternated, best of 3, the ratio and whether the runs are
   the same bits.

    python bench/bench_scale.py [--quick] [--cli-only] [--threads]
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

HERE = Path(__file__).resolve().parent
EXAMPLE = HERE.parent / "examples" / "uav_ring1000.toml"
sys.path.insert(0, str(HERE))

#: The python backend is skipped above this N (see the report printed).
PY_MAX_N = 1000


def design_text(N: int, hetero: bool = False, t_final: float = 1.0) -> str:
    text = EXAMPLE.read_text()
    text = re.sub(r"(?m)^agents = \d+", f"agents = {N}", text)
    text = re.sub(r"(?m)^t_final = .*$", f"t_final = {t_final!r}", text)
    text = text.replace('name = "uav-ring-1000"', f'name = "uav-ring-{N}{"-het" if hetero else ""}"')
    if hetero:
        entries = []
        for i in range(1, N + 1):
            c1 = 100.0 + i / N
            x0 = 0.1 + 0.1 * i / N
            entries.append(f"[[agents]]\nindex = {i}\ninitial_state = [{x0!r}, 0.1, 0.1, 0, 0, 0]\n"
                           f"controller = {{ C = [{c1!r}, 200] }}\n")
        text += "\n" + "\n".join(entries)
    return text


def timed(fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    return time.perf_counter() - t0, out


def bench_check(Ns, hetero: bool) -> list[dict]:
    from mascot.design.loader import loads_design
    from mascot.verify.check import check_design

    check_design(loads_design(design_text(4), "<warm-up>"))  # imports and first-call costs, not timed
    rows = []
    for N in Ns:
        text = design_text(N, hetero)
        t_load, d = timed(loads_design, text, f"<ring {N}>")
        t_chk, rep = timed(check_design, d)
        ok = getattr(rep, "ok", getattr(rep, "passed", None))
        rows.append({"N": N, "load": t_load, "check": t_chk, "total": t_load + t_chk, "ok": ok})
        print(f"  check {'hetero' if hetero else 'identical'} N = {N:5d}: load {t_load:7.3f} s, "
              f"check {t_chk:7.3f} s", flush=True)
    return rows


def bench_sim(Ns, T: float, h: float) -> list[dict]:
    from bench_codegen import rhs_operations

    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.simulate.compiled.simulator_process import run_simulator
    from mascot.simulate.compiled.backend import simulate_c
    from mascot.codegen.project_spec import network_spec
    from mascot.design.loader import loads_design
    from mascot.simulate.simulation import simulate
    from mascot.symbolic.closed_loop import build_closed_loop

    rows = []
    steps = round(T / h)
    for N in Ns:
        d = loads_design(design_text(N, t_final=T), f"<ring {N}>")
        t_loop, loop = timed(build_closed_loop, d)
        spec = network_spec(d)
        ops = rhs_operations(spec)
        row = {"N": N, "states": loop.size, "steps": steps, "build_loop": t_loop, "ops_rhs": ops["rhs"],
               "ops_step": ops["step"]}
        if N <= PY_MAX_N:
            simulate(loop, 10 * h, h, output_step=h * 10)  # warm-up (the RK4 Function's first call)
            t_py, res = timed(simulate, loop, T, h, output_step=1e-3)
            row["py_run"] = t_py
            row["py_per_agent_step"] = t_py / (N * steps)
            row["py_ns_op"] = 1e9 * t_py / (steps * ops["step"])
        with tempfile.TemporaryDirectory() as cache:
            os.environ["MASCOT_CACHE"] = cache
            t_build, project = timed(cached_build, d)
            t_sc, _ = timed(simulate_c, d, T, h, loop=loop, project=project, output_step=1e-3)
            best = float("inf")
            for _ in range(3):  # the compiled simulator alone (no signals), best of 3
                t_c, _ = timed(run_simulator, project / "mascot_sim", Path(cache) / "raw.bin", h,
                               round(1e-3 / h), round(T / 1e-3))
                best = min(best, t_c)
        row.update({"c_build": t_build, "c_simulate_c": t_sc, "c_run": best, "c_per_agent_step": best / (N * steps),
                    "c_ns_op": 1e9 * best / (steps * ops["step"])})
        rows.append(row)
        print(f"  sim N = {N:5d}: {loop.size} states, loop {t_loop:.2f} s, "
              f"py {row.get('py_run', float('nan')):.3f} s, C build {t_build:.2f} s, C run {best:.4f} s, "
              f"{ops['rhs']} ops/RHS", flush=True)
    return rows


def headline(N: int, T: float, h: float) -> dict:
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.simulate.compiled.backend import simulate_c
    from mascot.design.loader import loads_design

    with tempfile.TemporaryDirectory() as cache:
        os.environ["MASCOT_CACHE"] = cache
        t0 = time.perf_counter()
        d = loads_design(design_text(N, t_final=T), f"<ring {N}>")
        t_load = time.perf_counter() - t0
        t_build, project = timed(cached_build, d)
        t_first, res = timed(simulate_c, d, T, h)  # loop build + cached project + run + signals
        total_first = time.perf_counter() - t0
        t1 = time.perf_counter()
        d2 = loads_design(design_text(N, t_final=T), f"<ring {N}>")
        res2 = simulate_c(d2, T, h)
        total_cached = time.perf_counter() - t1
        from mascot.simulate.compiled.simulator_process import run_simulator
        every = round(1e-3 / h)
        samples = round(T / 1e-3)
        t_raw, _ = timed(run_simulator, project / "mascot_sim", Path(cache) / "raw.bin", h, every, samples)
    return {"N": N, "T": T, "h": h, "load": t_load, "build": t_build, "simulate_c_first": t_first,
            "total_first": total_first, "total_cached": total_cached, "run_alone": t_raw,
            "steps": res.steps, "diverged": res.diverged or res2.diverged, "states": res.w.shape[1]}


def _print(chk_id, chk_het, sim, hl, T) -> None:
    b = chk_id[0]
    print("\n1. check (load + check_design), identical agents, one pinned agent; ratios to N = 4")
    print("| N | load | check | total | total / N | ratio (total) | ratio (total / N) |")
    print("|---|---|---|---|---|---|---|")
    for r in chk_id:
        print(f"| {r['N']} | {r['load']:.3f} s | {r['check']:.3f} s | {r['total']:.3f} s | "
              f"{1e3 * r['total'] / r['N']:.2f} ms | {r['total'] / b['total']:.1f}x | "
              f"{(r['total'] / r['N']) / (b['total'] / b['N']):.2f}x |")
    print("\n   heterogeneous agents (own C and initial state each); ratios to identical N = 4")
    print("| N | load | check | total | total / N | ratio (total) | ratio (total / N) |")
    print("|---|---|---|---|---|---|---|")
    for r in chk_het:
        print(f"| {r['N']} | {r['load']:.3f} s | {r['check']:.3f} s | {r['total']:.3f} s | "
              f"{1e3 * r['total'] / r['N']:.2f} ms | {r['total'] / b['total']:.1f}x | "
              f"{(r['total'] / r['N']) / (b['total'] / b['N']):.2f}x |")
    s0 = sim[0]
    print(f"\n2. simulation, {T:g} s at h = 1e-4 ({s0['steps']} RK4 steps); per agent-step and ratios to N = 4")
    print("| N | states | ops / RHS | build_closed_loop | python run | python / agent-step | ratio | python ns/op "
          "| C build (gen + gcc) | simulate_c | C run (mascot_sim) | C / agent-step | ratio | C ns/op | python / C |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sim:
        py = (f"{r['py_run']:.3f} s | {1e6 * r['py_per_agent_step']:.3f} µs | "
              f"{r['py_per_agent_step'] / s0['py_per_agent_step']:.2f}x | {r['py_ns_op']:.2f}"
              if "py_run" in r else "skipped | – | – | –")
        ratio = f"{r['py_run'] / r['c_run']:.1f}x" if "py_run" in r else "–"
        print(f"| {r['N']} | {r['states']} | {r['ops_rhs']} | {r['build_loop']:.2f} s | {py} | {r['c_build']:.2f} s | "
              f"{r['c_simulate_c']:.3f} s | {r['c_run']:.4f} s | {1e9 * r['c_per_agent_step']:.0f} ns | "
              f"{r['c_per_agent_step'] / s0['c_per_agent_step']:.2f}x | {r['c_ns_op']:.2f} | {ratio} |")
    met = hl["total_first"] < 60
    print(f"\n3. headline: N = {hl['N']} ({hl['states']} states), {hl['T']:g} s at h = {hl['h']:g} "
          f"({hl['steps']} steps), C backend, fresh cache")
    print("| stage | time |")
    print("|---|---|")
    print(f"| load design | {hl['load']:.2f} s |")
    print(f"| generate + compile (cached_build) | {hl['build']:.2f} s |")
    print(f"| simulate_c (closed loop for the signals + run + read + signals) | {hl['simulate_c_first']:.2f} s |")
    print(f"| **total, first run** | **{hl['total_first']:.2f} s** |")
    print(f"| total, cached build (load + simulate_c) | {hl['total_cached']:.2f} s |")
    print(f"| run alone (mascot_sim) | {hl['run_alone']:.2f} s |")
    print(f"target < 60 s: {'MET' if met else 'NOT MET'} (diverged: {hl['diverged']})")


CLI_BUDGETS = {"simulate": (30.0, 1.5), "report": (60.0, None), "check": (5.0, None),
               "simulate 20 s": (90.0, 1.5), "report 20 s": (180.0, None)}
#: The paper's horizon at 1000 agents (issue 32): the audited run records w only at the audit's samples
#: (mascot_sim -a); RK4 at the design's step takes about 140 s a run on one core, so simulate uses the adaptive
#: Dormand-Prince (the report has no --method: RK4 at the design's step).
TWENTY = ["--t-final", "20", "--method", "rk45"]


def _tree_rss(root: int) -> int:
    """Resident bytes of ``root`` and every descendant (from /proc)."""
    parent: dict[int, int] = {}
    rss: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                parent[int(d)] = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{d}/statm") as f:
                rss[int(d)] = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, IndexError, ValueError):
            continue
    tree, frontier = {root}, [root]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parent.items() if pp == p and c not in tree]
        tree.update(kids)
        frontier += kids
    return sum(rss.get(p, 0) for p in tree)


def run_cli(args: list[str], cwd: Path) -> dict:
    """Run ``python -m mascot ARGS`` in ``cwd``; wall time, peak tree RSS, exit code."""
    import subprocess

    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "mascot", *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _tree_rss(proc.pid))
        time.sleep(0.1)
    wall = time.perf_counter() - t0
    err = proc.stderr.read() if proc.stderr else ""
    return {"wall": wall, "peak": peak, "code": proc.returncode, "stderr": err.strip().splitlines()[-1:] or [""]}


def bench_cli() -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="mascot-bench-cli-") as tmp:
        cwd = Path(tmp)
        design = str(EXAMPLE)
        run_cli(["simulate", design, "--backend", "c", "--out", "warm", "--quiet"], cwd)  # fills the build cache
        long = cwd / "ring20.toml"  # the same design over the paper's 20 s, for the report (it has no --t-final)
        long.write_text(EXAMPLE.read_text().replace("t_final = 1.0", "t_final = 20.0"))
        for name, args in (("simulate", ["simulate", design, "--backend", "c", "--out", "run", "--quiet"]),
                           ("report", ["report", design, "--backend", "c", "-o", "ring.pdf", "--quiet"]),
                           ("check", ["check", design, "--json"]),
                           ("simulate 20 s", ["simulate", design, "--backend", "c", "--out", "run20", "--quiet", *TWENTY]),
                           ("report 20 s", ["report", str(long), "--backend", "c", "-o", "ring20.pdf", "--quiet"])):
            print(f"  {name} ...", flush=True)
            r = run_cli(args, cwd)
            folder = {"simulate": cwd / "run", "simulate 20 s": cwd / "run20"}.get(name)
            files = sum(1 for _ in folder.iterdir()) if folder is not None and folder.exists() else None
            rows.append({"command": name, **r, "files": files, "load": os.getloadavg()[0]})
    return rows


def _print_cli(rows: list[dict]) -> None:
    print("\n4. through the CLI, examples/uav_ring1000.toml (1000 agents, 36 000 states, 1 s at 1e-4; and 20 s), C backend")
    print("| command | wall | budget | peak memory (tree) | budget | files | exit | load after |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        wb, mb = CLI_BUDGETS[r["command"]]
        ok_w = "ok" if r["wall"] <= wb else "OVER"
        ok_m = "" if mb is None else ("ok" if r["peak"] <= mb * 1e9 else "OVER")
        print(f"| mascot {r['command']} | {r['wall']:.1f} s | {wb:g} s {ok_w} | {r['peak'] / 1e9:.2f} GB | "
              f"{'' if mb is None else f'{mb:g} GB {ok_m}'} | {r['files'] if r['files'] is not None else ''} | "
              f"{r['code']} | {r['load']:.2f} |")
    for r in rows:
        if r["code"] != 0:
            print(f"  mascot {r['command']} exit {r['code']}: {r['stderr'][0]}")
    print(f"  (the 20 s runs: {' '.join(TWENTY)}; the report's design is the example with t_final = 20)")


def bench_threads(Ns=(20, 100, 1000), T1000: float = 0.5, repeats: int = 3) -> list[dict]:
    """Part 5 (issue 32, both cores): the compiled RK4 and rk45 (rtol 1e-8) alone (run_simulator, samples every
    0.1 s) at 1 and 2 threads, alternated, best of ``repeats`` each; the horizon scaled as 1000/N x ``T1000`` (rk45:
    4 times that); and
    whether the two runs are the same bits."""
    import numpy as np

    from mascot.design.loader import loads_design
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
    from mascot.simulate.compiled.simulator_process import run_simulator

    rows = []
    for N in Ns:
        T = T1000 * 1000 / N
        d = loads_design(design_text(N, t_final=T))
        exe = cached_build(d) / "mascot_sim"
        with tempfile.TemporaryDirectory() as tmp:
            inp = write_inputs(Path(tmp) / "inputs.bin", runtime_inputs(d))
            h = d.simulation.step
            every = int(round(0.1 / h))
            n = int(round(T / (every * h)))
            for method in ("rk4", "rk45"):
                kw = {} if method == "rk4" else {"rtol": 1e-8, "atol": 1e-10, "method": "rk45"}
                runs = n if method == "rk4" else 4 * n  # rk45 is about 8x faster: 4x the horizon, so start-up is small
                best, w = {}, {}
                for _ in range(repeats):
                    for th in (1, 2):
                        t0 = time.perf_counter()
                        raw, _ = run_simulator(exe, Path(tmp) / f"t{th}.bin", h, every, runs, inputs=inp,
                                               threads=th, **kw)
                        best[th] = min(best.get(th, float("inf")), time.perf_counter() - t0)
                        w[th] = raw.w
                rows.append({"N": N, "T": T * runs / n, "method": method, "one": best[1], "two": best[2],
                             "ratio": best[1] / best[2], "same_bits": bool(np.array_equal(w[1], w[2])),
                             "load": os.getloadavg()[0]})
                print(f"  N = {N:5d}, {T * runs / n:g} s, {method:4s}: 1 thread {best[1]:.2f} s, 2 threads {best[2]:.2f} s, "
                      f"{rows[-1]['ratio']:.2f}x, same bits: {rows[-1]['same_bits']}", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter horizons (0.005 s sweep, 0.1 s headline)")
    ap.add_argument("--cli-only", action="store_true", help="only part 4, the commands through the CLI")
    ap.add_argument("--threads", action="store_true", help="only part 5, the compiled RK4 on 1 and 2 threads")
    args = ap.parse_args(argv)
    import casadi
    import numpy

    print(f"python {sys.version.split()[0]}, casadi {casadi.__version__}, numpy {numpy.__version__}; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}", flush=True)
    if args.threads:
        print("5. both cores: the compiled RK4 and rk45 (samples every 0.1 s) at 1 and 2 threads, best of 3 alternated")
        bench_threads()
        print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
        return
    if args.cli_only:
        _print_cli(bench_cli())
        print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
        return
    h = 1e-4
    T = 0.005 if args.quick else 0.01
    chk_id = bench_check((4, 10, 100, 1000), False)
    chk_het = bench_check((10, 100, 1000), True)
    sim = bench_sim((4, 10, 100, 1000), T, h)
    hl = headline(1000, 0.1 if args.quick else 1.0, h)
    _print(chk_id, chk_het, sim, hl, T)
    _print_cli(bench_cli())
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
