r"""The signals the constants of M (77) bound, along a run: does a run stay where M holds?

The signals are those of :mod:`mascot.symbolic.bounded_signals` (filter B = −α̇,
disturbance D^{(r)}, weight W*, and the perturbations leader, leader_rate, unobserved of
:mod:`mascot.verify.theorem1` item 6); :func:`bounded_signals` supplies the perturbations
of the design as run (:func:`mascot.verify.proof_gaps.perturbations`). M is a constant only
on the set where the bounds hold: :func:`check_bounds_along` evaluates the signals along a
run and says whether and when they leave the design's ``[analysis.bounds]``, and
:func:`run_maxima` gives the smallest bounds one run satisfies. :mod:`.refute` builds
M(t, w) from the same expressions.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from mascot.symbolic.bounded_signals import Signal

from .compiled.function_cache import mapped

__all__ = ["Signal", "bounded_signals", "BoundsAlongRun", "check_bounds_along", "run_maxima"]


def bounded_signals(design, loop, lyap, t, w) -> list[Signal]:
    """:func:`mascot.symbolic.bounded_signals.bounded_signals` with the perturbations of ``design`` (as run)."""
    from mascot.symbolic.bounded_signals import bounded_signals as signals
    from mascot.verify.proof_gaps import perturbations

    per = {i: [(p.kind, p.subsystem) for p in ps] for i, ps in perturbations(design).items()}
    return signals(design, loop, lyap, t, w, per)


_KEY = {"filter": ("filter_bound", "filter"), "disturbance": ("disturbance_bound", "disturbance"),
        "weight": ("weight_bound", "weight"), "leader": ("leader_bound", "leader"),
        "leader_rate": ("leader_rate_bound", "leader_rate"), "unobserved": ("unobserved_bound", "unobserved")}
_SCALAR = ("leader", "leader_rate")  # one bound for every agent, no subsystem


@dataclass(frozen=True)
class BoundsAlongRun:
    """Whether the run stays where the design's bounds hold.

    Attributes
    ----------
    checked : int
        Signals with a bound in the design (others are not checked).
    holds : bool
        Every checked signal stays within its bound at every sample.
    first : dict or None
        The first sample where one does not: ``{"t", "key", "value", "bound"}``.
    worst : dict of str to float
        Per key, the largest value / bound over the run.
    """

    checked: int
    holds: bool
    first: dict | None
    worst: dict[str, float]


def run_maxima(design, loop, lyap, t: np.ndarray, w: np.ndarray) -> dict[str, tuple[float, int]]:
    """The largest value of every bounded signal along the samples, per ``[analysis.bounds]`` key.

    Returns ``{"filter[q]" | "disturbance[q]" | "weight[q]" | "unobserved[q]" | "leader" | "leader_rate": (max over agents and
    samples, the agent where it is reached)}``: the smallest bounds for which (66), (67), (76)
    and theorem1 item 6 hold along this run (not beyond it).
    """
    ts, ws = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    signals = bounded_signals(design, loop, lyap, ts, ws)
    if not signals:
        return {}
    # expanded to SX: on the paper's 20,001 samples the MX map took 7.1 s, the SX map 0.8 s (equal to 1.5e-12)
    fun = ca.Function("mascot_bounded_signals_all", [ts, ws],
                      [ca.vertcat(*[ca.sqrt(s.norm2) for s in signals])]).expand()
    with np.errstate(all="ignore"):
        vals = np.asarray(mapped(fun, len(t))(np.asarray(t)[None, :], np.asarray(w).T), dtype=float)
    out: dict[str, tuple[float, int]] = {}
    for j, s in enumerate(signals):
        key = _KEY[s.kind][1] + ("" if s.kind in _SCALAR else f"[{s.subsystem}]")
        v = float(np.max(vals[j])) if np.all(np.isfinite(vals[j])) else float("inf")
        if key not in out or v > out[key][0]:
            out[key] = (v, s.agent)
    return out


def check_bounds_along(design, loop, lyap, t: np.ndarray, w: np.ndarray) -> BoundsAlongRun:
    """Evaluate the bounded signals on the samples (t, w) against ``[analysis.bounds]``."""
    ts, ws = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    chosen = []
    for s in bounded_signals(design, loop, lyap, ts, ws):
        attr, name = _KEY[s.kind]
        value = getattr(design.agents[s.agent - 1].analysis, attr)
        bound = value if s.kind in _SCALAR else value.get(s.subsystem)
        if bound is not None:
            where = "" if s.kind in _SCALAR else f"[{s.subsystem}]"
            chosen.append((s, float(bound), f"agents[{s.agent}].analysis.bounds.{name}{where}"))
    if not chosen:
        return BoundsAlongRun(0, True, None, {})
    fun = ca.Function("mascot_bounded_signals", [ts, ws],
                      [ca.vertcat(*[ca.sqrt(s.norm2) for s, _, _ in chosen])]).expand()  # SX: see run_maxima
    with np.errstate(all="ignore"):
        vals = np.asarray(mapped(fun, len(t))(np.asarray(t)[None, :], np.asarray(w).T), dtype=float)  # (signals, K)
    bounds = np.array([b for _, b, _ in chosen])[:, None]
    over = ~(vals <= bounds)  # NaN counts as over
    worst = {key: float(np.nanmax(vals[j] / bounds[j, 0])) for j, (_, _, key) in enumerate(chosen)}
    if not over.any():
        return BoundsAlongRun(len(chosen), True, None, worst)
    k = int(np.argmax(over.any(axis=0)))
    j = int(np.argmax(over[:, k]))
    first = {"t": float(t[k]), "key": chosen[j][2], "value": float(vals[j, k]), "bound": chosen[j][1]}
    return BoundsAlongRun(len(chosen), False, first, worst)
