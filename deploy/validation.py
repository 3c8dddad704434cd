"""Validation of the generated code against CasADi (run by ``mascot codegen --build`` and the report).

Controller (:func:`validate_controllers`): every distinct controller's compiled
``_eval`` (u, ξ̇), ``_xi0`` (ξ(0)) and ``_update`` (u, ξ⁺ at the design's step) are
called through ctypes on ``samples`` random inputs (:func:`mascot.codegen.operating_points.random_inputs`) and
compared with the CasADi Functions they were generated from. The figure is
max over inputs k and output components c of |C − CasADi| / max(1, max_k |CasADi_c|):
the largest difference relative to each component's scale. Double builds must stay
within :data:`CONTROLLER_TOL`; a float build (true single precision, :mod:`.ctext`) within
:data:`FLOAT_CONTROLLER_TOL` = 128 float epsilons against the double Functions.

Simulation (:func:`validate_simulation`): the compiled closed loop against the CasADi
RK4 backend (:func:`mascot.simulate.simulation.simulate`) on the same step and output grid.
The figure is max over samples k and components c of |w_C − w_CasADi| / s_c with
s_c = max_k |w_CasADi[k, c]| floored at 1e-6 max |w_CasADi| (components that stay near
0 are measured against the trajectory's scale). If a run diverges, the samples both
runs kept are compared and the result says so. The default horizon is
:data:`DEFAULT_HORIZON` (or the design's, if shorter); ``horizon=None`` means the
design's full horizon.
"""

from __future__ import annotations

import math

import ctypes
import json
import time
from pathlib import Path

import casadi as ca
import numpy as np

from mascot.codegen.operating_points import random_inputs
from mascot.codegen.project_spec import CodegenSpec
from mascot.codegen.discrete_update import update_expressions

__all__ = ["validate_project", "CONTROLLER_TOL", "FLOAT_CONTROLLER_TOL", "SIMULATION_TOL", "DEFAULT_HORIZON", "validate_controllers", "validate_simulation", "check_validation",
           "deviation"]

CONTROLLER_TOL = 1e-12
#: The float build against the double CasADi Function: 128 float epsilons (2^-23) relative, room for the
#: rounding of the inputs to float and of a few hundred float operations (measured on the paper: 5e-7).
FLOAT_CONTROLLER_TOL = 128 * float(np.finfo(np.float32).eps)
SIMULATION_TOL = 1e-9
DEFAULT_HORIZON = 1.0
_LIB = "libmascot_agent.so"


def _err(c: np.ndarray, ref: np.ndarray) -> float:
    if ref.size == 0:
        return 0.0
    if not np.all(np.isfinite(c)):
        return float("inf")
    scale = np.maximum(1.0, np.abs(ref).max(axis=1, keepdims=True))
    return float((np.abs(c - ref) / scale).max())


class _Lib:
    """ctypes access to the wrappers of ``mascot_agent.h`` in ``libmascot_agent.so``."""

    def __init__(self, path: Path, real: str):
        self.lib = ctypes.CDLL(str(path))
        self.dtype = np.float64 if real == "double" else np.float32
        self.ptr = ctypes.POINTER(ctypes.c_double if real == "double" else ctypes.c_float)
        self.iptr = ctypes.POINTER(ctypes.c_longlong)

    def arr(self, a) -> tuple[np.ndarray, object]:
        a = np.ascontiguousarray(a, dtype=self.dtype)
        return a, a.ctypes.data_as(self.ptr)

    def fn(self, name: str, n_real_args: int, with_h: bool = False):
        f = getattr(self.lib, name)
        real = ctypes.c_double if self.dtype == np.float64 else ctypes.c_float
        args = [self.ptr] * n_real_args + [self.iptr, self.ptr]
        if with_h:
            args.insert(4, real)
        f.argtypes, f.restype = args, ctypes.c_int
        return f


def _columns(inputs: list[np.ndarray], pinned: bool, m: int) -> list[list[np.ndarray]]:
    K = inputs[0].shape[1]
    cols = []
    for k in range(K):
        x, xn = inputs[0][:, k], inputs[1][:, k]
        yd = inputs[2][:, k] if pinned else np.zeros(max(1, m))
        cols.append([x, xn, yd, inputs[-1][:, k]])
    return cols


def validate_controllers(project: Path, spec: CodegenSpec, real: str = "double", samples: int = 1000,
                         step: float = 1e-4, seed: int = 0) -> dict:
    """Compare the compiled controllers with CasADi (see the module docstring); one row per controller."""
    lib = _Lib(Path(project) / _LIB, real)
    work = json.loads((Path(project) / "mascot_codegen.json").read_text())["work"]
    rows = []
    for cs in spec.controllers:
        f, init = cs.controller.function, cs.controller.init
        ins = random_inputs(spec, cs, samples, seed)
        K, s, nxi = samples, spec.s, cs.nxi
        u_ref, dxi_ref = (np.asarray(o) for o in f.map(K)(*ins))
        xi0_ref = np.asarray(init.map(K)(*ins[:-1]))
        stepf = ca.Function("mascot_validate_step", *update_expressions(f)[:2])
        u2_ref, xin_ref = (np.asarray(o) for o in stepf.map(K)(*ins, np.full((1, K), step)))
        ev, x0f, upd = lib.fn(cs.name + "_eval", 6), lib.fn(cs.name + "_xi0", 4), lib.fn(cs.name + "_update", 5, True)
        sz = [work[cs.name + e] for e in ("", "_init", "_step")]  # as <CTRL>_SZ_IW/_SZ_W of mascot_agent.h
        iw = (ctypes.c_longlong * max(1, *(z["iw"] for z in sz)))()
        w, wp = lib.arr(np.zeros(max(1, sz[0]["w"], sz[1]["w"], sz[2]["w"] + nxi)))
        out = {k: np.zeros((n, K)) for k, n in (("u", s), ("dxi", nxi), ("xi0", nxi), ("u2", s), ("xin", nxi))}
        u, up = lib.arr(np.zeros(max(1, s)))
        d, dp = lib.arr(np.zeros(max(1, nxi)))
        start = time.perf_counter()
        for k, (x, xn, yd, xi) in enumerate(_columns(ins, cs.controller.pinned, spec.m)):
            (x, xp), (xn, xnp), (yd, ydp), (xi, xip) = (lib.arr(v if v.size else np.zeros(1)) for v in (x, xn, yd, xi))
            ev(xp, xnp, ydp, xip, up, dp, iw, wp)
            out["u"][:, k], out["dxi"][:, k] = u[:s], d[:nxi]
            x0f(xp, xnp, ydp, dp, iw, wp)
            out["xi0"][:, k] = d[:nxi]
            upd(xp, xnp, ydp, xip, step, up, iw, wp)
            out["u2"][:, k], out["xin"][:, k] = u[:s], xi[:nxi]
        per_call = (time.perf_counter() - start) / (3 * K)
        errs = {"u": _err(out["u"], u_ref), "dxi": _err(out["dxi"], dxi_ref), "xi0": _err(out["xi0"], xi0_ref),
                "update_u": _err(out["u2"], u2_ref), "update_xi": _err(out["xin"], xin_ref)}
        rows.append({"controller": cs.index, "agents": list(cs.agents), "samples": K, "errors": errs,
                     "max": max(errs.values()), "ctypes_call_s": per_call})
    worst = max(r["max"] for r in rows)
    tol = CONTROLLER_TOL if real == "double" else FLOAT_CONTROLLER_TOL
    return {"real": real, "samples": samples, "step": step, "controllers": rows, "max": worst,
            "tolerance": tol, "passed": bool(worst <= tol)}


def deviation(w_c: np.ndarray, w_ref: np.ndarray) -> float:
    """The simulation figure of the module docstring (inf if the C samples are not finite)."""
    if w_ref.size == 0:
        return 0.0
    if not np.all(np.isfinite(w_c)):
        return float("inf")
    s = np.abs(w_ref).max(axis=0)
    s = np.maximum(s, 1e-6 * max(float(s.max()), 1e-300))
    return float((np.abs(w_c - w_ref) / s).max())


VALIDATION_WORK = 5e7
"""Steps × states of the CasADi reference run :func:`report_horizon` allows: the paper
example (144 states) is compared over the default 1 s; 1000 agents (36 000 states), whose
CasADi run costs about 17 µs per agent-step, over 0.138 s instead of 170 s of reference."""


def report_horizon(design, work: float = VALIDATION_WORK) -> float:
    """The comparison horizon for a report: :data:`DEFAULT_HORIZON`, shortened to ``work``
    steps × states of the CasADi run (a multiple of the output step, at least one)."""
    from mascot.simulate.output_grid import output_step_for

    h, T = float(design.simulation.step), min(DEFAULT_HORIZON, float(design.simulation.t_final))
    steps = max(1, int(work // max(1, design.state_size)))
    if steps * h >= T:
        return T
    dt = output_step_for(T, h)
    return max(dt, math.floor(steps * h / dt) * dt)


def check_validation(design, horizon: float | None = DEFAULT_HORIZON, step: float | None = None, *,
                     option: str | None = None) -> None:
    """Refuse, before any work, a comparison whose two runs (both keep every state) exceed the limits.

    ``horizon`` None: the design's whole horizon. The refusal names ``option`` when given.
    """
    from mascot.simulate.run_size import check_runs
    from mascot.simulate.output_grid import output_step_for

    h = float(step if step is not None else design.simulation.step)
    T = design.simulation.t_final if horizon is None else min(float(horizon), design.simulation.t_final)
    check_runs(design, T, h, output_step_for(T, h), [True, True], option=option,
               hint="validate on a shorter horizon (--validation-horizon)")


def validate_simulation(design, *, horizon: float | None = DEFAULT_HORIZON, step: float | None = None,
                        variant: str | None = None, observer: bool = True, network: bool = True,
                        project: Path | None = None) -> dict:
    """Run both backends on the same grid and compare (see the module docstring)."""
    from mascot.simulate.output_grid import output_step_for
    from mascot.simulate.simulation import simulate
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.simulate.compiled.backend import simulate_c

    h = float(step if step is not None else design.simulation.step)
    full = design.simulation.t_final
    T = full if horizon is None else min(float(horizon), full)
    dt = output_step_for(T, h)
    check_validation(design, horizon, step)
    loop = build_closed_loop(design, variant, observer=observer, network=network)
    t0 = time.perf_counter()
    ref = simulate(loop, T, h, output_step=dt)
    t_py = time.perf_counter() - t0
    res = simulate_c(design, T, h, variant=variant, observer=observer, network=network, output_step=dt, loop=loop,
                     project=project)
    K = min(ref.w.shape[0], res.w.shape[0])
    dev = deviation(res.w[:K], ref.w[:K])
    return {"horizon": T, "full_horizon": full, "is_full": T >= full, "step": h, "output_step": dt,
            "samples": int(K), "compared_until": float(ref.t[K - 1]) if K else 0.0,
            "diverged": bool(ref.diverged or res.diverged), "diverged_at": ref.diverged_at,
            "same_divergence": ref.diverged_at == res.diverged_at, "max_rel_deviation": dev,
            "tolerance": SIMULATION_TOL, "passed": bool(dev <= SIMULATION_TOL and ref.diverged_at == res.diverged_at),
            "wall_python": t_py, "wall_c": res.wall_time}


def validate_project(design, project: Path, gen, horizon: float | None, samples: int, variant, observer: bool,
                   network: bool) -> dict:
    """``make all shared`` in ``project``, run ``./mascot_example``, validate controller and simulation.

    Returns ``{"built": True, "example": {...}, "controller": ...,
    "simulation": ...}``: :func:`validate_controllers` on ``samples`` random inputs and
    :func:`validate_simulation` over ``horizon`` seconds (None: the design's).
    """
    import subprocess

    from mascot.kernel.files import refuse_links_below

    from mascot.codegen.toolchain import make

    refuse_links_below(project, option="-o")  # again right before make: nothing it writes goes through a link
    make(project, ("all", "shared"))
    p = subprocess.run([str(project / "mascot_example")], capture_output=True, text=True, timeout=120)
    example = {"ok": p.returncode == 0, "returncode": p.returncode, "output": p.stdout.strip().splitlines()[-1:]}
    ctrl = validate_controllers(project, gen.spec, gen.real, samples, design.simulation.step)
    sim = validate_simulation(design, horizon=horizon, variant=variant, observer=observer, network=network,
                              project=project)
    return {"built": True, "example": example, "controller": ctrl, "simulation": sim}
