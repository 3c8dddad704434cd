"""Simulating through the faults of a design, phase by phase.

The horizon is cut at every fault's start and end (rounded to the output grid). In each
phase the closed loop is rebuilt with the graph in force (:func:`mascot.design.faults.topology_at`)
and the other faults (:class:`mascot.symbolic.closed_loop.PhaseFaults`), and integrated
from the state the previous phase ended in. The results are joined into one
:class:`~mascot.simulate.trajectory.SimulationResult`; :func:`phase_metrics` gives the final-window
metrics of every phase.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import casadi as ca
import numpy as np

from mascot.design.resolved import Design, GraphSpec
from mascot.design.faults import topology_at
from .metrics import compute_metrics
from .simulation import simulate
from mascot.symbolic.closed_loop import ClosedLoop, PhaseFaults, build_closed_loop
from .trajectory import SimulationResult

__all__ = ["phase_cuts", "simulate_with_faults", "phase_metrics", "shifted_loop"]


def phase_cuts(design: Design, t_final: float, output_step: float) -> list[float]:
    """Phase boundaries: 0, every fault start/end inside the horizon (on the output grid), t_final."""
    grid = {round(x / output_step) * output_step for f in design.faults for x in (f.start, f.end)
            if 0 < x < t_final}
    return sorted({0.0, *grid, t_final})


def shifted_loop(loop: ClosedLoop, t0: float, w0: np.ndarray) -> ClosedLoop:
    """The same loop seen from time t0: rhs(τ, w) = rhs(t0 + τ, w), starting at w0."""
    tau, w = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    rhs = ca.Function("mascot_phase_rhs", [tau, w], [loop.rhs(tau + t0, w)], ["t", "w"], ["dw"])
    sig = ca.Function("mascot_phase_signals", [tau, w], list(loop.signals(tau + t0, w)), ["t", "w"],
                      ["y", "yd", "z1", "u"])
    return dataclasses.replace(loop, rhs=rhs, signals=sig, w0=np.asarray(w0, dtype=float))


def _actuators(design: Design) -> frozenset[int]:
    """The agents a rate limit acts on at any time of the run (they carry an actuator state)."""
    return frozenset(i for f in design.faults if f.kind == "rate-limit" for i in f.agents)


def _phase_faults(design: Design, t: float, frozen: dict[int, np.ndarray]) -> PhaseFaults:
    sat: dict[int, float] = {}
    rate: dict[int, float] = {}
    noise = []
    steps: dict[tuple[int, int], np.ndarray] = {}
    held = {}
    for f in design.faults:
        if not f.active(t):
            continue
        if f.kind == "saturation":
            for i in f.agents:
                sat[i] = min(sat.get(i, np.inf), f.limit)
        elif f.kind == "rate-limit":
            for i in f.agents:
                rate[i] = min(rate.get(i, np.inf), f.rate)
        elif f.kind == "noise" and f.std > 0:
            noise.append((f.agents, f.std, f.seed))
        elif f.kind == "disturbance-step":
            for i in f.agents:
                steps[(i, f.subsystem)] = steps.get((i, f.subsystem), 0) + np.asarray(f.value)
        elif f.kind == "dropout" and f.mode == "freeze":
            for i in f.agents:
                held[i] = frozen[(id(f), i)]
    return PhaseFaults(frozen=held, saturation=sat, noise=tuple(noise), disturbance_step=steps,
                       actuators=_actuators(design), rate=rate)


def simulate_with_faults(design: Design, variant: str | None, *, observer: bool, network: bool, t_final: float,
                         step: float, output_step: float, method: str = "rk4",
                         progress: Callable[[float], None] | None = None) -> tuple[ClosedLoop, SimulationResult,
                                                                                 list[tuple[float, float]]]:
    """Run ``design`` through its faults; returns (the fault-free loop, the joined result, the phases)."""
    m = design.system.dim
    nominal = build_closed_loop(design, variant, observer=observer, network=network,
                                faults=PhaseFaults(actuators=_actuators(design)))
    cuts = phase_cuts(design, t_final, output_step)
    w, pieces, frozen, steps = nominal.w0, [], {}, 0
    for a, b in zip(cuts[:-1], cuts[1:]):
        mid = 0.5 * (a + b)
        for f in design.faults:  # capture what a frozen agent's neighbours keep seeing
            if f.kind == "dropout" and f.mode == "freeze" and f.active(mid):
                for i in f.agents:
                    frozen.setdefault((id(f), i), np.array(w[nominal.layout[i - 1].x][:m]))
        A, h = topology_at(mid, design.graph.adjacency, design.graph.pinning, design.faults)
        phase_design = dataclasses.replace(design, graph=GraphSpec(A, h))
        loop = build_closed_loop(phase_design, variant, observer=observer, network=network,
                                 faults=_phase_faults(design, mid, frozen))
        cb = (lambda tau, a=a: progress(a + tau)) if progress else None
        res = simulate(shifted_loop(loop, a, w), b - a, step, method=method, output_step=output_step, progress=cb)
        pieces.append((a, res))
        steps += res.steps
        w = res.w[-1]
        if res.diverged or res.interrupted:
            break
    t = np.concatenate([a + r.t if k == 0 else a + r.t[1:] for k, (a, r) in enumerate(pieces)])

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(r, name) if k == 0 else getattr(r, name)[1:] for k, (_, r) in enumerate(pieces)])

    last_a, last = pieces[-1]
    result = dataclasses.replace(
        last, t=t, w=cat("w"), y=cat("y"), yd=cat("yd"), z1=cat("z1"), u=cat("u"), steps=steps,
        diverged_at=None if last.diverged_at is None else last_a + last.diverged_at,
        wall_time=sum(r.wall_time for _, r in pieces))
    return nominal, result, list(zip(cuts[:-1], cuts[1:]))


def phase_metrics(result: SimulationResult, phases: list[tuple[float, float]]) -> list[dict]:
    """Final-window metrics (last 25 %) of every phase that has samples."""
    out = []
    for a, b in phases:
        sel = (result.t >= a - 1e-12) & (result.t <= b + 1e-12)
        if sel.sum() < 2:
            continue
        piece = dataclasses.replace(result, t=result.t[sel], w=result.w[sel], y=result.y[sel], yd=result.yd[sel],
                                    z1=result.z1[sel], u=result.u[sel])
        out.append({"start": a, "end": b, "metrics": compute_metrics(piece).to_json()})
    return out
