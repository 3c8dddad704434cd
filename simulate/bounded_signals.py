r"""The closed-loop signals that the unknown constants of M (77) bound, as CasADi expressions.

M of (77) holds only where its constants bound these signals (66)-(67), (76), (6):

* ``filter`` (B̄_i^q): B_i^q = −α̇_i^q, the derivative of the virtual control the DSC
  filter (19) sees; α = ᾱ + Υᾱ̇ since ε = ᾱ − α = −Υᾱ̇ (65);
* ``disturbance`` (β_i^{qr}): D_i^{q(r)}, the r-th total derivative of the compounded
  disturbance, D^{(r−1)} from :mod:`mascot.symbolic.lyapunov` differentiated once more
  along the closed loop;
* ``weight`` (‖W_i^{q*}‖): the least-squares W* of (6), a constant;
* ``leader`` (Ȳ): |y^d(t)|, for each agent whose ϖ_iᵀG_i¹z_i² theorem1 bounds into M
  (item 6: n = 2, laws as printed, pinned);
* ``leader_rate`` (Ȳ₁): |ẏ^d(t)|, for every agent of a ``tracking`` loop (theorem1 item 6);
* ``unobserved`` (D̄^q): |D_i^q(t, x̄^q)|, the compounded disturbance (6)-(7) of a subsystem
  without an observer (theorem1 item 6).

``design`` is the design *as run*: the variant and switches of ``loop`` (a design whose
agents run ``tracking``, or have no observer, when the loop does); its perturbations
(:func:`mascot.verify.proof_gaps.perturbations`) say which agents carry the last three.

So M is a constant only on the set where the bounds hold, and the bounds describe
closed-loop signals: :func:`check_bounds_along` evaluates the signals along a run and
says whether and when they leave the design's ``[analysis.bounds]``;
:mod:`.refute` builds M(t, w) from the same expressions.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Signal", "bounded_signals", "BoundsAlongRun", "check_bounds_along"]


@dataclass(frozen=True)
class Signal:
    """One bounded signal: its kind, agent and subsystem, and its norm's square as an MX of (t, w)."""

    kind: str  # "filter" | "disturbance" | "weight" | "leader" | "leader_rate" | "unobserved"
    agent: int
    subsystem: int
    norm2: ca.MX


def bounded_signals(design, loop, lyap, t: ca.MX, w: ca.MX) -> list[Signal]:
    """Every signal of the module docstring for ``loop`` (MX symbols ``t``, ``w``), in a fixed order."""
    f = loop.rhs(t, w)

    def ddt(e: ca.MX) -> ca.MX:  # total derivative along the closed loop
        return ca.jtimes(e, w, f) + ca.jacobian(e, t)

    out = []
    for agent, lay in zip(design.agents, loop.layout):
        for q, sl in lay.alpha_bar.items():  # (66), (67)
            alpha = w[sl] + ca.DM(np.atleast_2d(agent.Upsilon[q - 1])) @ f[sl]
            out.append(Signal("filter", agent.index, q, ca.sumsqr(ddt(alpha))))
    D, _ = lyap.disturbance(t, w)
    off = 0
    for agent_index, q in lyap.blocks:  # (76)
        agent = design.agents[agent_index - 1]
        m, r = design.system.dim, agent.observer.order
        out.append(Signal("disturbance", agent_index, q, ca.sumsqr(ddt(D[off + (r - 1) * m: off + r * m]))))
        off += m * r
    for fit in lyap.fits:  # (6)
        out.append(Signal("weight", fit.agent, fit.subsystem, ca.MX(float(np.sum(fit.W ** 2)))))
    from mascot.symbolic.lyapunov import true_disturbance
    from mascot.verify.proof_gaps import perturbations

    yd = loop.signals(t, w)[1]
    W_star = {(f.agent, f.subsystem): f.W for f in lyap.fits}
    for agent_index, ps in perturbations(design).items():  # theorem1 item 6
        agent, lay = design.agents[agent_index - 1], loop.layout[agent_index - 1]
        for p in ps:
            if p.kind == "leader":
                out.append(Signal("leader", agent_index, p.subsystem, ca.sumsqr(yd)))
            elif p.kind == "leader_rate":
                out.append(Signal("leader_rate", agent_index, p.subsystem, ca.sumsqr(ca.jacobian(yd, t))))
            else:  # unobserved: D^q = Δf + d (− Γ⁻¹W*⊙Φ with an active network), (6)-(7)
                q = p.subsystem
                stars = {q: W_star[(agent_index, q)]} if (agent_index, q) in W_star else {}
                D = true_disturbance(design, agent, (q,), stars).call([t, w[lay.x]])[0]
                out.append(Signal("unobserved", agent_index, q, ca.sumsqr(D)))
    return out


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
        vals = np.asarray(fun.map(len(t))(np.asarray(t)[None, :], np.asarray(w).T), dtype=float)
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
        vals = np.asarray(fun.map(len(t))(np.asarray(t)[None, :], np.asarray(w).T), dtype=float)  # (signals, K)
    bounds = np.array([b for _, b, _ in chosen])[:, None]
    over = ~(vals <= bounds)  # NaN counts as over
    worst = {key: float(np.nanmax(vals[j] / bounds[j, 0])) for j, (_, _, key) in enumerate(chosen)}
    if not over.any():
        return BoundsAlongRun(len(chosen), True, None, worst)
    k = int(np.argmax(over.any(axis=0)))
    j = int(np.argmax(over[:, k]))
    first = {"t": float(t[k]), "key": chosen[j][2], "value": float(vals[j, k]), "bound": chosen[j][1]}
    return BoundsAlongRun(len(chosen), False, first, worst)
