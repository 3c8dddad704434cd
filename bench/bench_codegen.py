"""Benchmark of the generated code on the paper example (issue 5); all figures from one run.

    python bench/bench_codegen.py [--quick] [--json FILE]

1. Controller: ns per call of each distinct controller's compiled ``_eval`` (u and ξ̇)
   and ``_update`` (one RK4 step of ξ: four evaluations), timed in C (a harness
   compiled here, best of 5 x 100000 calls), beside the CasADi virtual machine
   (``Function.map`` over 20000 inputs, per input) and a Python call of the Function.
2. Operations: the generated closed-loop RHS's operation count (CasADi instructions that
   are not inputs, outputs or constants, over every agent's controller and plant and
   the leader) and per RK4 step (4 RHS + the 13 vector operations per state of the
   step); ns per operation achieved by the simulator.
3. Whole simulation (20 s, --quick: 2 s): the compiled simulator (``mascot_sim``, best
   of 3) at h = 1e-4 (the paper's step) and coarser steps, the CasADi RK4 backend at
   1e-4, and scipy ``solve_ivp`` RK45, LSODA and BDF (CasADi RHS, exact CasADi Jacobian
   for the implicit ones) over a tolerance sweep (:data:`RTOLS`, atol = 1e-2 rtol, best
   of 2, each method stops at the first tolerance that matches). Accuracy of every run: max over the 1e-3 output
   grid of |w - w_ref| / max |w_ref| (relative to the trajectory's scale, 8.1e4 here: the
   HODO states eta), against a fine reference, the compiled RK4 at h = 1e-3/320. RK4
   converges with order 4 down to h = 2.5e-4; below, rounding in the high-gain observer
   sets a floor near 1e-8. "Matched accuracy": the scipy run with the least time whose
   error is at most the C run's at h = 1e-4.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # 144 x 144 LU: threads only
    os.environ.setdefault(_var, "1")  # contend (BDF's timings varied 20x on a shared 2-CPU machine)

import numpy as np  # noqa: E402

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "mascot_agent.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(void) {
  const long N = 100000;
  double sink = 0;
%BLOCKS%
  printf("sink %g\n", sink);
  return 0;
}
"""

BLOCK = r"""
  {
    casadi_real x[] = {%X%}, xn[] = {%XN%}, yd[] = {%YD%}, xi0[] = {%XI%}, xi[%NXI%], dxi[%NXI%], u[%NU%];
    casadi_int iw[%M%_SZ_IW]; casadi_real w[%M%_SZ_W];
    double best_e = 1e9, best_u = 1e9, t0; long k, r, j;
    for (r = 0; r < 5; ++r) {
      t0 = now();
      for (k = 0; k < N; ++k) { x[0] += 1e-12; %F%_eval(x, xn, yd, xi0, u, dxi, iw, w); sink += u[0]; }
      if ((now() - t0) / N < best_e) best_e = (now() - t0) / N;
      for (j = 0; j < %NXI%; ++j) xi[j] = xi0[j];
      t0 = now();
      for (k = 0; k < N; ++k) { %F%_update(x, xn, yd, xi, 1e-4, u, iw, w); sink += u[0]; }
      if ((now() - t0) / N < best_u) best_u = (now() - t0) / N;
    }
    printf("ctrl %d %.3f %.3f\n", %C%, 1e9 * best_e, 1e9 * best_u);
  }
"""


#: Tolerance sweep (half decades) of the adaptive runs, C and scipy alike; atol = 1e-2 rtol.
RTOLS = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10)


def _list(a) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(a).ravel()) or "0"


def controller_timing(project: Path, spec) -> dict:
    import casadi as ca

    from mascot.codegen.build import compiler
    from mascot.codegen.samples import operating_point, random_inputs

    blocks = []
    for cs in spec.controllers:
        pt = operating_point(spec, cs)
        yd = pt[2] if cs.controller.pinned else np.zeros(1)
        sub = {"%X%": _list(pt[0]), "%XN%": _list(pt[1]), "%YD%": _list(yd), "%XI%": _list(pt[-1]),
               "%NXI%": str(max(1, cs.nxi)), "%NU%": str(spec.s), "%M%": cs.name.upper(), "%F%": cs.name,
               "%C%": str(cs.index)}
        b = BLOCK
        for k, v in sub.items():
            b = b.replace(k, v)
        blocks.append(b)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "bench_ctrl.c"
        src.write_text(HARNESS.replace("%BLOCKS%", "".join(blocks)))
        exe = Path(tmp) / "bench_ctrl"
        srcs = [str(project / f"mascot_ctrl{cs.index}.c") for cs in spec.controllers] + [str(project / "mascot_agent.c")]
        subprocess.run([compiler(), "-O2", "-std=c99", "-ffp-contract=off", f"-I{project}", str(src), *srcs, "-lm",
                        "-o", str(exe)], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    rows = {}
    for line in out.splitlines():
        if line.startswith("ctrl "):
            _, c, e, u = line.split()
            rows[int(c)] = {"c_eval_ns": float(e), "c_update_ns": float(u)}
    for cs in spec.controllers:
        f = cs.controller.function
        K = 20000
        ins = random_inputs(spec, cs, K)
        fm = f.map(K)
        t0 = time.perf_counter()
        fm(*ins)
        vm = (time.perf_counter() - t0) / K
        pt = [ca.DM(v) for v in operating_point(spec, cs)]
        t0 = time.perf_counter()
        for _ in range(2000):
            f(*pt)
        rows[cs.index].update({"casadi_vm_ns": 1e9 * vm, "casadi_python_call_ns": 1e9 * (time.perf_counter() - t0) / 2000,
                               "ops": _ops(f), "agents": list(cs.agents)})
    return rows


def _ops(f) -> int:
    import casadi as ca

    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in skip)


def rhs_operations(spec) -> dict:
    per_rhs = _ops(spec.leader)
    for i in range(spec.N):
        per_rhs += _ops(spec.controllers[spec.agent_ctrl[i] - 1].controller.function)
        per_rhs += _ops(spec.plants[spec.agent_plant[i] - 1].function)
    return {"rhs": per_rhs, "step": 4 * per_rhs + 13 * spec.size, "state": spec.size, "edges": spec.edges}


def run_c(exe: Path, T: float, h: float, out_dt: float, repeats: int = 3,
          rtol: float | None = None, inputs: Path | None = None) -> tuple[float, np.ndarray, int]:
    """Best-of-``repeats`` seconds of one ``mascot_sim`` run (RK4 step h, or Dormand-Prince at rtol), w, evals.

    ``inputs``: the design's runtime inputs file (a cached build may hold another design's defaults).
    """
    from mascot.codegen.csim import run_simulator

    every = max(1, round(out_dt / h))
    samples = int(np.floor(T / out_dt + 1e-9))
    best, W, ev = float("inf"), None, 0
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            t0 = time.perf_counter()
            raw, _ = run_simulator(exe, Path(tmp) / "t.bin", out_dt / every, every, samples, rtol=rtol,
                                   atol=None if rtol is None else rtol * 1e-2, inputs=inputs)
            best = min(best, time.perf_counter() - t0)
            W, ev = raw.w, raw.evals
    return best, W, ev


def scipy_callables(loop):
    import casadi as ca

    t, w = ca.SX.sym("t"), ca.SX.sym("w", loop.size)
    expr = loop.rhs(t, w)
    sx = ca.Function("mascot_bench_rhs", [t, w], [expr])
    jac = ca.Function("mascot_bench_jac", [t, w], [ca.jacobian(expr, w)])
    cands = {"SX Function": lambda tt, ww: np.asarray(sx(tt, ww)).ravel(),
             "MX Function": lambda tt, ww: np.asarray(loop.rhs(tt, ww)).ravel()}
    times = {}
    for name, f in cands.items():
        f(0.0, loop.w0)
        t0 = time.perf_counter()
        for _ in range(500):
            f(0.1, loop.w0)
        times[name] = (time.perf_counter() - t0) / 500
    name = min(times, key=times.get)
    return name, times[name], cands[name], (lambda tt, ww: np.asarray(jac(tt, ww)))


def run_scipy(f, jac, w0, T, grid, target, W_ref, rtols, repeats: int = 2) -> list[dict]:
    from scipy.integrate import solve_ivp

    rows = []
    for method in ("RK45", "LSODA", "BDF"):
        for rtol in rtols:
            kw = {"jac": jac} if method != "RK45" else {}
            el = float("inf")
            for _ in range(repeats):  # best of `repeats`: the machine may be shared
                t0 = time.perf_counter()
                sol = solve_ivp(f, (0.0, T), w0, method=method, rtol=rtol, atol=rtol * 1e-2, t_eval=grid, **kw)
                el = min(el, time.perf_counter() - t0)
            err = deviation(sol.y.T, W_ref) if sol.success else float("inf")
            rows.append({"method": method, "rtol": rtol, "seconds": el, "nfev": int(sol.nfev),
                         "njev": int(getattr(sol, "njev", 0)), "error": err})
            print(f"  scipy {method:5s} rtol {rtol:.0e}: {el:7.2f} s, {sol.nfev:7d} RHS, error {err:.2e}", flush=True)
            if err <= target:
                break
    return rows


def deviation(w: np.ndarray, w_ref: np.ndarray) -> float:
    """max |w - w_ref| / max |w_ref| (inf when w is not finite or has the wrong shape)."""
    if w.shape != w_ref.shape or not np.all(np.isfinite(w)):
        return float("inf")
    return float(np.abs(w - w_ref).max() / np.abs(w_ref).max())


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 s horizon instead of 20 s")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    args = ap.parse_args(argv)
    from mascot.codegen.build import cached_build
    from mascot.codegen.spec import network_spec
    from mascot.design.loader import load_design
    from mascot.simulate.simulation import simulate

    design = load_design(None)
    T, h, dt = (2.0 if args.quick else design.simulation.t_final), design.simulation.step, 1e-3
    project = cached_build(design)
    spec = network_spec(design)
    exe = project / "mascot_sim"
    from mascot.codegen.inputs import runtime_inputs, write_inputs

    inputs = write_inputs(project / "bench-inputs.bin", runtime_inputs(design))
    print(f"paper example: N = {spec.N}, {spec.size} states, {spec.edges} edges, horizon {T:g} s; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}", flush=True)

    ctrl = controller_timing(project, spec)
    ops = rhs_operations(spec)
    t_ref, W_ref, _ = run_c(exe, T, dt / 320, dt, repeats=1, inputs=inputs)
    c_rows = []
    for hc in (1e-4, 2e-4, 2.5e-4, 5e-4, 1e-3):
        sec, W, ev = run_c(exe, T, hc, dt, inputs=inputs)
        c_rows.append({"method": "rk4", "h": hc, "seconds": sec, "error": deviation(W, W_ref), "evals": ev})
    for rtol in RTOLS:
        sec, W, ev = run_c(exe, T, dt, dt, rtol=rtol, inputs=inputs)
        c_rows.append({"method": "rk45", "rtol": rtol, "seconds": sec, "error": deviation(W, W_ref), "evals": ev})
    c_paper = c_rows[0]
    loop = spec.loop
    py = simulate(loop, T, h, output_step=dt)
    name, call_s, f, jac = scipy_callables(loop)
    print(f"scipy RHS: {name}, {1e6 * call_s:.1f} us per call", flush=True)
    grid = np.arange(W_ref.shape[0]) * dt
    sp = run_scipy(f, jac, loop.w0, T, grid, c_paper["error"], W_ref, RTOLS)

    def cheapest(rows, err):
        ok = [r for r in rows if r["error"] <= err]
        return min(ok, key=lambda r: r["seconds"]) if ok else None

    frontier = []  # every scipy run against the cheapest C run (either method) at least as accurate
    for r in sp:
        c = cheapest(c_rows, r["error"]) if np.isfinite(r["error"]) else None
        if c:
            frontier.append({**r, "c": c, "ratio": r["seconds"] / c["seconds"]})
    ns_op = 1e9 * c_paper["seconds"] / (round(T / c_paper["h"]) * ops["step"])
    res = {"horizon": T, "controllers": ctrl, "operations": ops, "ns_per_op": ns_op, "reference_seconds": t_ref,
           "c": c_rows, "casadi_rk4": {"seconds": py.wall_time, "error": deviation(py.w, W_ref)}, "scipy_rhs": name,
           "scipy_rhs_call_s": call_s, "scipy": sp, "best_scipy": cheapest(sp, c_paper["error"]),
           "best_c": cheapest(c_rows, c_paper["error"]), "frontier": frontier}
    res["load_average_end"] = os.getloadavg()[0]
    _print(res)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=float))
    return res


def _label(c: dict) -> str:
    return f"C RK4 h = {c['h']:.1e}" if c["method"] == "rk4" else f"C DP5 rtol {c['rtol']:.0e}"


def _print(r: dict) -> None:
    print("\ncontroller, ns per call:        C _eval   C _update (4 evals)   CasADi VM   Python call   ops")
    for c, v in r["controllers"].items():
        print(f"  controller {c} (agents {','.join(map(str, v['agents']))}):  {v['c_eval_ns']:9.0f}  "
              f"{v['c_update_ns']:14.0f}  {v['casadi_vm_ns']:14.0f}  {v['casadi_python_call_ns']:12.0f}  {v['ops']:5d}")
    o = r["operations"]
    print(f"\nclosed-loop RHS: {o['rhs']} operations; RK4 step {o['step']} operations ({o['state']} states, "
          f"{o['edges']} edges); simulator at h = 1e-4: {r['ns_per_op']:.3f} ns per operation")
    c0, py, b, bc = r["c"][0], r["casadi_rk4"], r["best_scipy"], r["best_c"]
    print(f"\nwhole simulation, {r['horizon']:g} s, samples every 1e-3 s (error: max |w - w_ref| / max |w_ref|, "
          f"w_ref = C RK4 at h = 3.125e-6):")
    for c in r["c"]:
        print(f"  {_label(c):22s} {c['seconds']:7.3f} s  {c['evals']:7d} RHS  error {c['error']:.2e}")
    print(f"  CasADi RK4 backend h = 1.0e-04: {py['seconds']:7.3f} s  error {py['error']:.2e}")
    print(f"\n  C RK4 vs the CasADi RK4 backend, same step 1e-4: {py['seconds'] / c0['seconds']:.1f}x faster")
    per_eval = c0["seconds"] / c0["evals"]
    print(f"  per RHS evaluation: C {1e6 * per_eval:.2f} us (RK4 run / evaluations, output included) vs scipy's "
          f"call of the CasADi RHS {1e6 * r['scipy_rhs_call_s']:.1f} us: {r['scipy_rhs_call_s'] / per_eval:.0f}x")
    if b:
        print(f"  matched accuracy (error <= {c0['error']:.2e}, C RK4 at the paper's step): best scipy {b['method']} "
              f"rtol {b['rtol']:.0e} {b['seconds']:.3f} s ({b['nfev']} RHS + {b['njev']} Jacobians);")
        print(f"    C RK4 h = 1e-4 {c0['seconds']:.3f} s -> {b['seconds'] / c0['seconds']:.1f}x faster; best C "
              f"({_label(bc)}) {bc['seconds']:.3f} s -> {b['seconds'] / bc['seconds']:.1f}x faster")
    else:
        print(f"  no scipy run reached the C error {c0['error']:.2e}")
    print("  equal accuracy, every scipy run vs the cheapest C run at least as accurate:")
    for f in r["frontier"]:
        print(f"    {f['method']:5s} rtol {f['rtol']:.0e}: {f['seconds']:7.3f} s (error {f['error']:.1e})  vs  "
              f"{_label(f['c']):22s} {f['c']['seconds']:6.3f} s   ratio {f['ratio']:6.1f}x")


if __name__ == "__main__":
    main()
