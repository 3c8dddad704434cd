"""Benchmark of the generated code (issues 5 and 19); all figures of one case from one run.

    python bench/bench_codegen.py [--quick] [--ring1000] [--stiff] [--json FILE]

1. Controller: ns per call of each distinct controller's compiled ``_eval`` (u and ξ̇)
   and ``_update`` (one RK4 step of ξ: four evaluations), timed in C (a harness
   compiled here, best of 5 x 100000 calls), beside the CasADi virtual machine
   (``Function.map`` over 20000 inputs, per input) and a Python call of the Function.
2. Operations: the generated closed-loop RHS's operation count (CasADi instructions that
   are not inputs, outputs or constants, over every agent's controller and plant and
   the leader), per RK4 step (4 RHS + the 13 vector operations per state of the step),
   and of the generated Jacobian blocks; ns per operation achieved by the simulator.
3. Whole simulation, side by side (:func:`compare`), on the paper example (20 s, --quick
   2 s), with --ring1000 also on examples/uav_ring1000.toml shortened to 0.1 s, with
   --stiff also on the paper example with a 100x faster DSC filter (tau = 1e-4 s, 2 s):
   every compiled method (``mascot_sim``: RK4 at the design's step and coarser,
   Dormand-Prince ``rk45``, each Rosenbrock tableau of simulate/compiled/templates/rosenbrock_*.h (mascot_ros.h) and
   ``auto`` (auto_switch.h: rk45 while not stiff, Rodas5P while stiff) and ``vern6`` (verner.h: Verner's 6(5)
   pair) over a tolerance sweep, best of 3), and every peer on the same closed loop: scipy
   ``solve_ivp`` RK45, LSODA, BDF and Radau (the CasADi RHS called from Python, the exact
   CasADi Jacobian, sparse for the 36,000-state ring where scipy takes one), CasADi's own
   CVODES and IDAS (``casadi.integrator`` on the SX closed loop, CasADi's Jacobian and
   sparse linear solver). Tolerances :data:`RTOLS` (atol = 1e-2 rtol), from loose to tight;
   each method stops at the first that matches. Error of every run: max over the output
   grid of |w - w_ref| / max |w_ref| against one reference (the compiled RK4 at
   h = 1e-3/320 = 3.125e-6 s; ring: h/8 = 1.25e-5 s, whose error is ~4096x below RK4's at h).
   "Matched accuracy": error <= that of the compiled RK4 at the design's step (when no peer
   reaches it, the best accuracy both reach); the ratio is (best peer's time) / (best
   compiled method's time), each the fastest run at that accuracy. Wall times of compiled runs include the
   process, writing every 1e-3 s sample (state and u) and reading it back; the best runs
   are also timed with samples every 0.1 s ("integration only") and with only y, y^d and
   z^1 at every 1e-3 s sample ("signals", ``-s y,yd,z1``: what the metrics read). On the paper example also the
   CasADi RK4 backend at the design's step, the per-evaluation ratio of the compiled RHS to
   scipy's call of the CasADi RHS, and every scipy run against the cheapest compiled run at
   least as accurate (issue 5's figures).
   η per compiled method (issue 32): RHS evaluations × the time of one evaluation / the run's
   time, for the default run and the signals-only run ("η sig"); the time of one evaluation is
   the integration-only RK4 run at the design's step times the RHS share of its operations
   (4 RHS of the RK4 step's operations), per evaluation: η = 1 is all time in the RHS.
   ``--json``: per case ``ratio`` (best peer / best compiled, end to end) and ``ratio_to_cvodes``
   (CasADi CVODES at matched accuracy / best compiled, end to end: issue 32's ≥ 3× on the paper example).
   Runtime on 2 shared cores: the paper case about 3 min, --ring1000 about 8 min more (scipy's
   Radau and BDF on 36,000 states), --stiff about 2 min more.
"""

from __future__ import annotations

import argparse
import json
import os
import re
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


#: Tolerance sweep (half decades) of the adaptive runs, compiled and peers alike; atol = 1e-2 rtol.
RTOLS = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10)
#: A run longer than this (s) ends its method's sweep (its row says so).
BUDGET = 240.0
SCIPY = ("RK45", "LSODA", "BDF", "Radau")
CASADI = ("cvodes", "idas")


def _list(a) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(a).ravel()) or "0"


def controller_timing(project: Path, spec) -> dict:
    import casadi as ca

    from mascot.codegen.toolchain import compiler
    from mascot.codegen.operating_points import operating_point, random_inputs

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


def _jac_ops(spec) -> int:
    import casadi as ca

    from mascot.simulate.compiled.jacobian_blocks import jacobian_expressions, jacobian_kinds

    kind_of, firsts = jacobian_kinds(spec)
    per_kind = {}
    for k, i in enumerate(firsts, start=1):
        ins, outs, *_ = jacobian_expressions(spec, i)
        per_kind[k] = _ops(ca.Function("j", ins, outs, {"cse": True}))
    return sum(per_kind[k] for k in kind_of)


def deviation(w: np.ndarray, w_ref: np.ndarray) -> float:
    """max |w - w_ref| / max |w_ref| (inf when w is not finite or has the wrong shape)."""
    if w.shape != w_ref.shape or not np.all(np.isfinite(w)):
        return float("inf")
    return float(np.abs(w - w_ref).max() / np.abs(w_ref).max())


def run_c(exe: Path, T: float, dt: float, *, h: float | None = None, method: str | None = None,
          rtol: float | None = None, inputs: Path | None = None, repeats: int = 3,
          signals: tuple[str, ...] | None = None, shape: tuple[int, int] | None = None) -> dict:
    """Best-of-``repeats`` wall time of one ``mascot_sim`` run: RK4 at ``h``, or ``method`` at ``rtol``
    (``signals``: the record's blocks, default w and u)."""
    from mascot.simulate.compiled.simulator_process import run_simulator

    every = 1 if h is None else max(1, round(dt / h))
    samples = int(np.floor(T / dt + 1e-9))
    best, raw = float("inf"), None
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            t0 = time.perf_counter()
            raw, _ = run_simulator(exe, Path(tmp) / "t.bin", dt / every, every, samples, rtol=rtol,
                                   atol=None if rtol is None else rtol * 1e-2, inputs=inputs, method=method,
                                   signals=signals, shape=shape)
            best = min(best, time.perf_counter() - t0)
            if best > 2.0:  # long runs once
                break
    return {"seconds": best, "w": raw.w, "evals": raw.evals, "steps": raw.steps, "counts": raw.counts}


def compiled_rows(exe: Path, T: float, dt: float, h: float, W_ref, inputs: Path, target_of, full: bool) -> list[dict]:
    """RK4 at h, 2.5h, 5h, 10h; rk45 and every Rosenbrock tableau over RTOLS (all, or up to the first match)."""
    from mascot.simulate.compiled.simulator_process import ROSENBROCK

    rows = []
    for hc in (h, 2.5 * h, 5 * h, 10 * h):
        if hc > dt * 1.0000001:
            continue
        r = run_c(exe, T, dt, h=hc, inputs=inputs)
        rows.append({"method": "rk4", "h": hc, "seconds": r["seconds"], "error": deviation(r["w"], W_ref),
                     "evals": r["evals"], "jacobians": 0, "factorizations": 0, "steps": r["steps"]})
        print(f"  C rk4 h {hc:.2e}: {r['seconds']:.3f} s, error {rows[-1]['error']:.2e}", flush=True)
    target = target_of(rows)
    for method in ("rk45", *ROSENBROCK, "auto", "vern6"):
        for rtol in RTOLS:
            r = run_c(exe, T, dt, method=method, rtol=rtol, inputs=inputs, repeats=5)
            c = r["counts"]
            rows.append({"method": method, "rtol": rtol, "seconds": r["seconds"], "error": deviation(r["w"], W_ref),
                         "evals": r["evals"], "jacobians": c.get("jacobians", 0),
                         "factorizations": c.get("factorizations", 0), "steps": r["steps"],
                         "lu_nonzeros": c.get("lu_nonzeros"), "jacobian_nonzeros": c.get("jacobian_nonzeros"),
                         **({k: c[k] for k in ("dp_steps", "ros_steps", "switches") if k in c})})
            print(f"  C {method:8s} rtol {rtol:.0e}: {r['seconds']:.3f} s, {r['evals']} RHS, "
                  f"{c.get('jacobians', 0)} Jacobians, error {rows[-1]['error']:.2e}"
                  + (f" ({c['dp_steps']} Dormand-Prince + {c['ros_steps']} Rodas5P steps, {c['switches']} switches)"
                     if "switches" in c else ""), flush=True)
            if (not full and rows[-1]["error"] <= target) or r["seconds"] > BUDGET:
                break
    return rows


def _scipy_callables(loop, sparse: bool):
    import casadi as ca
    import scipy.sparse as sps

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
        for _ in range(50):
            f(0.1, loop.w0)
        times[name] = (time.perf_counter() - t0) / 50
    name = min(times, key=times.get)
    if sparse:
        sp = jac.sparsity_out(0)
        rows, cols = sp.get_triplet()

        def J(tt, ww):
            v = np.asarray(jac(tt, ww).nonzeros())
            return sps.csc_matrix((v, (rows, cols)), shape=sp.shape)
    else:
        def J(tt, ww):
            return np.asarray(jac(tt, ww))
    return name, times[name], cands[name], J, (t, w, expr)


def peer_rows(loop, T: float, grid, W_ref, target: float) -> tuple[list[dict], dict]:
    """Every peer over RTOLS up to its first match (or the budget): scipy's four methods, CasADi CVODES and IDAS."""
    import casadi as ca
    from scipy.integrate import solve_ivp

    big = loop.size > 2000
    name, call_s, f, jac, (t, w, expr) = _scipy_callables(loop, sparse=big)
    info = {"scipy_rhs": name, "scipy_rhs_call_s": call_s, "skipped": {}}
    print(f"  scipy RHS: {name}, {1e6 * call_s:.1f} us per call", flush=True)
    rows = []
    for method in SCIPY:
        if method == "LSODA" and big:
            info["skipped"]["LSODA"] = (f"scipy's LSODA takes a dense or banded Jacobian only ({loop.size}^2 doubles: "
                                        f"{8 * loop.size ** 2 / 1e9:.0f} GB; the ring's band is the whole matrix)")
            continue
        for rtol in RTOLS:
            kw = {"jac": jac} if method != "RK45" else {}
            el, reps = float("inf"), 0
            while reps < 2 and not (reps == 1 and el > 5):  # best of 2 unless a run takes > 5 s
                t0 = time.perf_counter()
                sol = solve_ivp(f, (0.0, T), loop.w0, method=method, rtol=rtol, atol=rtol * 1e-2, t_eval=grid, **kw)
                el, reps = min(el, time.perf_counter() - t0), reps + 1
            err = deviation(sol.y.T, W_ref) if sol.success else float("inf")
            rows.append({"method": f"scipy {method}", "rtol": rtol, "seconds": el, "evals": int(sol.nfev),
                         "jacobians": int(getattr(sol, "njev", 0) or 0),
                         "factorizations": int(getattr(sol, "nlu", 0) or 0),
                         "error": err})
            print(f"  scipy {method:5s} rtol {rtol:.0e}: {el:7.2f} s, {sol.nfev:7d} RHS, {rows[-1]['jacobians']} "
                  f"Jacobians, error {err:.2e}", flush=True)
            if err <= target or el > BUDGET:
                break
    for plugin in CASADI:
        t0 = time.perf_counter()
        for rtol in RTOLS:
            opts = {"abstol": rtol * 1e-2, "reltol": rtol, "max_num_steps": 10 ** 8}
            t0 = time.perf_counter()
            dae = {"x": w, "t": t, "ode": expr}
            F = ca.integrator("mascot_bench_" + plugin, plugin, dae, 0.0, list(grid[1:]), opts)
            build = time.perf_counter() - t0
            el, reps, out = float("inf"), 0, None
            while reps < 2 and not (reps == 1 and el > 5):
                t0 = time.perf_counter()
                try:
                    out = F(x0=loop.w0)
                except RuntimeError:
                    out = None
                el, reps = min(el, time.perf_counter() - t0), reps + 1
            st = F.stats()
            Wp = np.vstack([loop.w0, np.asarray(out["xf"]).T]) if out is not None else np.full_like(W_ref, np.nan)
            err = deviation(Wp, W_ref)
            rows.append({"method": f"casadi {plugin}", "rtol": rtol, "seconds": el, "build_seconds": build,
                         "evals": int(st.get("nfevals", 0) or 0), "jacobians": int(st.get("nlinsetups", 0) or 0),
                         "factorizations": int(st.get("nlinsetups", 0) or 0), "steps": int(st.get("nsteps", 0) or 0),
                         "error": err})
            print(f"  CasADi {plugin:6s} rtol {rtol:.0e}: {el:7.2f} s (+ {build:.2f} s to build), {rows[-1]['evals']} "
                  f"RHS, {rows[-1]['jacobians']} Jacobians, error {err:.2e}", flush=True)
            if err <= target or el > BUDGET:
                break
    return rows, info


def cheapest(rows, err):
    ok = [r for r in rows if r["error"] <= err]
    return min(ok, key=lambda r: r["seconds"]) if ok else None


def compare(design, T: float, label: str, *, ref_h: float, full_c: bool = True, casadi_rk4: bool = False) -> dict:
    """Section 3 for one design and horizon (see the module docstring)."""
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
    from mascot.codegen.project_spec import network_spec

    h, dt = design.simulation.step, 1e-3
    with tempfile.TemporaryDirectory() as tmp:  # the build cost, from nothing
        from mascot.codegen.toolchain import make
        from mascot.simulate.compiled.project import generate_project

        g0 = time.perf_counter()
        generate_project(design, Path(tmp) / "p")
        gen_s = time.perf_counter() - g0
        make(Path(tmp) / "p", ("mascot_sim",))
        build_s = time.perf_counter() - g0
    project = cached_build(design)
    spec = network_spec(design)
    exe = project / "mascot_sim"
    inputs = write_inputs(project / "bench-inputs.bin", runtime_inputs(design))
    ops = rhs_operations(spec)
    ops["jacobian"] = _jac_ops(spec)
    print(f"\n[{label}] N = {spec.N}, {spec.size} states, {spec.edges} edges, horizon {T:g} s; generate {gen_s:.2f} s, "
          f"generate + compile {build_s:.2f} s; load average {os.getloadavg()[0]:.2f}", flush=True)
    ref = run_c(exe, T, dt, h=ref_h, inputs=inputs, repeats=1)
    W_ref = ref["w"]
    print(f"  reference: C RK4 h = {ref_h:.3e}, {ref['seconds']:.1f} s", flush=True)

    def target_of(rows):
        return next(r["error"] for r in rows if r["method"] == "rk4" and r["h"] == h)

    c_rows = compiled_rows(exe, T, dt, h, W_ref, inputs, target_of, full_c)
    target = target_of(c_rows)
    grid = np.arange(W_ref.shape[0]) * dt
    p_rows, info = peer_rows(spec.loop, T, grid, W_ref, target)
    best_c, best_p = cheapest(c_rows, target), cheapest(p_rows, target)
    common = target
    if best_p is None:  # no peer reached it: the best accuracy both reach
        common = max(min(r["error"] for r in p_rows), min(r["error"] for r in c_rows))
        best_c, best_p = cheapest(c_rows, common), cheapest(p_rows, common)
    per_method = {}
    for r in c_rows + p_rows:
        m = r["method"]
        if r["error"] <= common and (m not in per_method or r["seconds"] < per_method[m]["seconds"]):
            per_method[m] = r
    for r in c_rows:  # integration only: samples every 0.1 s; signals: only y, y^d, z^1 at every sample
        if per_method.get(r["method"]) is r:
            kw = {"h": r["h"]} if r["method"] == "rk4" else {"method": r["method"], "rtol": r["rtol"]}
            r["seconds_coarse"] = run_c(exe, T, 0.1, inputs=inputs, repeats=5, **kw)["seconds"]
            r["seconds_signals"] = run_c(exe, T, dt, inputs=inputs, repeats=5, signals=("y", "yd", "z1"),
                                         shape=(spec.N, spec.m), **kw)["seconds"]
    rk4 = next(r for r in c_rows if r["method"] == "rk4" and r["h"] == h)
    ns_op = 1e9 * rk4["seconds"] / (round(T / h) * ops["step"])
    # η, the distance to the arithmetic limit (issue 32): the time of one RHS evaluation is the integration-only
    # RK4 run at the design's step, its share of the step's operations (4 RHS of ops["step"]) per evaluation;
    # η = evaluations × that time / the run's time, for the default run and the signals-only run
    coarse = rk4.get("seconds_coarse") or run_c(exe, T, 0.1, inputs=inputs, repeats=5, h=h)["seconds"]
    t_eval = coarse * (4 * ops["rhs"] / ops["step"]) / rk4["evals"]
    for r in c_rows:
        if per_method.get(r["method"]) is r:
            r["seconds_per_eval"] = t_eval
            r["eta"] = r["evals"] * t_eval / r["seconds"]
            if "seconds_signals" in r:
                r["eta_signals"] = r["evals"] * t_eval / r["seconds_signals"]
    extra = {}
    if casadi_rk4:  # the figures of issue 5: the CasADi RK4 backend, per evaluation, every scipy run's frontier
        from mascot.simulate.simulation import simulate

        py = simulate(spec.loop, T, h, output_step=dt)
        extra["casadi_rk4"] = {"seconds": py.wall_time, "error": deviation(py.w, W_ref)}
        extra["per_eval_ratio"] = info["scipy_rhs_call_s"] / (rk4["seconds"] / rk4["evals"])
        extra["frontier"] = [{**x, "c": cheapest(c_rows, x["error"]),
                              "ratio": x["seconds"] / cheapest(c_rows, x["error"])["seconds"]}
                             for x in p_rows if x["method"].startswith("scipy") and cheapest(c_rows, x["error"])]
    res = {"label": label, "N": spec.N, "states": spec.size, "horizon": T, "generate_seconds": gen_s,
           "build_seconds": build_s, "operations": ops, "ns_per_op_rk4": ns_op, "reference_seconds": ref["seconds"],
           "target": target, "common_accuracy": common, "compiled": c_rows, "peers": p_rows, "peer_info": info,
           "best_compiled": best_c, "best_peer": best_p, "per_method": per_method,
           "ratio": best_p["seconds"] / best_c["seconds"] if best_c and best_p else None,
           "ratio_to_cvodes": (per_method["casadi cvodes"]["seconds"] / best_c["seconds"]
                               if best_c and "casadi cvodes" in per_method else None),
           "load_average_end": os.getloadavg()[0], **extra}
    _print_case(res)
    return res


def _label(r: dict) -> str:
    if r["method"] == "rk4":
        return f"C rk4 h {r['h']:.1e}"
    name = r["method"] if " " in r["method"] else f"C {r['method']}"
    return f"{name} rtol {r['rtol']:.0e}"


def _print_case(r: dict) -> None:
    o = r["operations"]
    print(f"\n[{r['label']}] {r['states']} states; RHS {o['rhs']} operations, RK4 step {o['step']}, Jacobian blocks "
          f"{o['jacobian']}; C RK4 at the design's step: {r['ns_per_op_rk4']:.3f} ns per operation")
    print(f"  matched accuracy: error <= {r['target']:.2e} (C RK4 at the design's step)"
          + ("" if r["common_accuracy"] == r["target"] else
             f"; no peer reached it, compared at {r['common_accuracy']:.2e}, the best accuracy both reach"))
    print(f"  {'method':26s} {'error':>9s} {'wall s':>9s} {'integr. s':>9s} {'signals s':>9s} {'RHS':>8s} {'Jac':>6s} "
          f"{'LU':>6s} {'η':>5s} {'η sig':>5s}  ratio to best peer")
    bp = r["best_peer"]
    for m, row in sorted(r["per_method"].items(), key=lambda kv: kv[1]["seconds"]):
        ratio = bp["seconds"] / row["seconds"] if bp else float("nan")
        coarse = f"{row['seconds_coarse']:9.3f}" if "seconds_coarse" in row else f"{'':9s}"
        sig = f"{row['seconds_signals']:9.3f}" if "seconds_signals" in row else f"{'':9s}"
        eta = f"{row['eta']:5.2f}" if "eta" in row else f"{'':5s}"
        eta_s = f"{row['eta_signals']:5.2f}" if "eta_signals" in row else f"{'':5s}"
        print(f"  {_label(row):26s} {row['error']:9.2e} {row['seconds']:9.3f} {coarse} {sig} {row['evals']:8d} "
              f"{row.get('jacobians', 0):6d} {row.get('factorizations', 0):6d} {eta} {eta_s}  {ratio:8.2f}x")
    missing = sorted({x["method"] for x in r["compiled"] + r["peers"]} - set(r["per_method"]))
    for m in missing:
        rows = [x for x in r["compiled"] + r["peers"] if x["method"] == m]
        b = min(rows, key=lambda x: x["error"])
        print(f"  {m:26s} did not reach it: best error {b['error']:.2e} ({_label(b)}, {b['seconds']:.2f} s)")
    for m, why in r["peer_info"]["skipped"].items():
        print(f"  scipy {m:20s} not run: {why}")
    if "casadi_rk4" in r:
        py, rk4 = r["casadi_rk4"], next(x for x in r["compiled"] if x["method"] == "rk4")
        print(f"  CasADi RK4 backend, the design's step: {py['seconds']:.3f} s, error {py['error']:.2e}; C RK4 "
              f"{py['seconds'] / rk4['seconds']:.1f}x faster; per RHS evaluation C vs scipy's call of the CasADi RHS: "
              f"{r['per_eval_ratio']:.0f}x")
        print("  equal accuracy, every scipy run vs the cheapest compiled run at least as accurate:")
        for f in r["frontier"]:
            print(f"    {_label(f):26s} {f['seconds']:7.3f} s (error {f['error']:.1e})  vs  {_label(f['c']):24s} "
                  f"{f['c']['seconds']:6.3f} s   ratio {f['ratio']:6.1f}x")
    bc = r["best_compiled"]
    if bc and bp:
        print(f"  best compiled {_label(bc)} {bc['seconds']:.3f} s (integration only, samples every 0.1 s: "
              f"{bc['seconds_coarse']:.3f} s; only y, y^d, z1 at every sample: {bc['seconds_signals']:.3f} s) vs best "
              f"peer {_label(bp)} {bp['seconds']:.3f} s: {r['ratio']:.1f}x (integration only: "
              f"{bp['seconds'] / bc['seconds_coarse']:.1f}x; signals only: {bp['seconds'] / bc['seconds_signals']:.1f}x)")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 s paper horizon instead of 20 s")
    ap.add_argument("--ring1000", action="store_true", help="also examples/uav_ring1000.toml over 0.1 s")
    ap.add_argument("--stiff", action="store_true", help="also the paper example with a 100x faster DSC filter, 2 s")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    args = ap.parse_args(argv)
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.codegen.project_spec import network_spec
    from mascot.design.loader import load_design

    design = load_design(None)
    project = cached_build(design)
    spec = network_spec(design)
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}", flush=True)
    res = {"controllers": controller_timing(project, spec), "cases": []}
    _print_controllers(res["controllers"])
    res["cases"].append(compare(design, 2.0 if args.quick else design.simulation.t_final, "paper example",
                                ref_h=1e-3 / 320, casadi_rk4=True))
    root = Path(__file__).resolve().parents[1] / "examples"
    if args.ring1000:
        ring = load_design(root / "uav_ring1000.toml")
        res["cases"].append(compare(ring, 0.1, "uav_ring1000, 0.1 s", ref_h=ring.simulation.step / 8,
                                    full_c=False))
    if args.stiff:
        text = (root / "jin2023_uav.toml").read_text()
        text = re.sub(r"(?m)^filter_time_constants = \[0\.01\]", "filter_time_constants = [0.0001]", text)
        text = re.sub(r'(?m)^name = ".*"', 'name = "jin2023-uav-stiff-filter"', text)
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "stiff.toml").write_text(text)
            stiff = load_design(Path(tmp) / "stiff.toml")
        res["cases"].append(compare(stiff, 2.0, "paper, DSC filter tau = 1e-4 s, 2 s", ref_h=1e-3 / 320,
                                    full_c=False))
    print("\nsummary (matched accuracy, best compiled vs best peer):")
    for c in res["cases"]:
        bc, bp = c["best_compiled"], c["best_peer"]
        if bc and bp:
            print(f"  {c['label']:38s} {_label(bc)} {bc['seconds']:.3f} s vs {_label(bp)} {bp['seconds']:.3f} s: "
                  f"{c['ratio']:.1f}x (target 50x: {'met' if c['ratio'] >= 50 else 'not met'})")
    if args.json:
        def clean(x):
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items() if k != "w"}
            if isinstance(x, list):
                return [clean(v) for v in x]
            return x
        args.json.write_text(json.dumps(clean(res), indent=1, default=float))
    return res


def _print_controllers(ctrl: dict) -> None:
    print("\ncontroller, ns per call:        C _eval   C _update (4 evals)   CasADi VM   Python call   ops")
    for c, v in ctrl.items():
        print(f"  controller {c} (agents {','.join(map(str, v['agents']))}):  {v['c_eval_ns']:9.0f}  "
              f"{v['c_update_ns']:14.0f}  {v['casadi_vm_ns']:14.0f}  {v['casadi_python_call_ns']:12.0f}  {v['ops']:5d}")


if __name__ == "__main__":
    main()
