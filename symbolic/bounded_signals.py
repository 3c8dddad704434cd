r"""The closed-loop signals that the constants of M (77) bound, as CasADi expressions of (t, w).

M of (77) holds only where its constants bound these signals (66)-(67), (76), (6):

* ``filter`` (B̄_i^q): B_i^q = −α̇_i^q, the derivative of the virtual control the DSC
  filter (19) sees; α = ᾱ + Υᾱ̇ since ε = ᾱ − α = −Υᾱ̇ (65);
* ``disturbance`` (β_i^{qr}): D_i^{q(r)}, the r-th total derivative of the compounded
  disturbance, D^{(r−1)} from :mod:`.lyapunov` differentiated once more along the loop;
* ``weight`` (‖W_i^{q*}‖): the least-squares W* of (6), a constant;
* and the perturbations of :mod:`mascot.verify.theorem1` item 6, where the caller says
  they are present: ``leader`` |y^d(t)|, ``leader_rate`` |ẏ^d(t)|, ``unobserved``
  |D_i^q(t, x̄^q)| (the compounded disturbance (6)-(7) of a subsystem without an observer).

``design`` is the design *as run* (the variant and switches of ``loop``). The same
expressions serve ``mascot refute`` (M at a state), the audit along a run
(:mod:`mascot.simulate.bounded_signals`) and the region certificate (their suprema over
a sublevel set of V, :mod:`mascot.verify.region`); with SX symbols the loop's
Functions are expanded to SX first.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .lyapunov import true_disturbance

__all__ = ["Signal", "bounded_signals"]


@dataclass(frozen=True)
class Signal:
    """One bounded signal of an agent: its kind, subsystem and value (a column of MX or SX of (t, w))."""

    kind: str  # "filter" | "disturbance" | "weight" | "leader" | "leader_rate" | "unobserved"
    agent: int
    subsystem: int
    value: ca.MX | ca.SX

    @property
    def norm2(self) -> ca.MX | ca.SX:
        """|value|²."""
        return ca.sumsqr(self.value)


def _call(fun: ca.Function, symbolic: bool, *args):
    """``fun(*args)``; for SX arguments an MX Function is expanded to SX first."""
    if symbolic and not fun.is_a("SXFunction"):
        fun = fun.expand()
    return fun(*args)


def bounded_signals(design, loop, lyap, t, w, perturbed: Mapping[int, Iterable[tuple[str, int]]] = ()) -> list[Signal]:
    """Every signal of the module notes for ``loop`` (symbols ``t``, ``w``: MX or SX), in a fixed order.

    ``perturbed``: agent -> the (kind, q) of its perturbations
    (:func:`mascot.verify.proof_gaps.perturbations`).
    """
    sx = isinstance(w, ca.SX)
    f = _call(loop.rhs, sx, t, w)

    def ddt(e):  # total derivative along the closed loop
        return ca.jtimes(e, w, f) + ca.jacobian(e, t)

    out = []
    for agent, lay in zip(design.agents, loop.layout):
        for q, sl in lay.alpha_bar.items():  # (66), (67)
            alpha = w[sl] + ca.mtimes(ca.DM(np.atleast_2d(agent.Upsilon[q - 1])), f[sl])
            out.append(Signal("filter", agent.index, q, -ddt(alpha)))
    D, _ = _call(lyap.disturbance, sx, t, w)
    off = 0
    for agent_index, q in lyap.blocks:  # (76)
        agent = design.agents[agent_index - 1]
        m, r = design.system.dim, agent.observer.order
        out.append(Signal("disturbance", agent_index, q, ddt(D[off + (r - 1) * m: off + r * m])))
        off += m * r
    for fit in lyap.fits:  # (6)
        out.append(Signal("weight", fit.agent, fit.subsystem, ca.DM(fit.W)))
    yd = _call(loop.signals, sx, t, w)[1]
    W_star = {(fit.agent, fit.subsystem): fit.W for fit in lyap.fits}
    for agent_index, kinds in dict(perturbed).items():  # theorem1 item 6
        agent, lay = design.agents[agent_index - 1], loop.layout[agent_index - 1]
        for kind, q in kinds:
            if kind == "leader":
                out.append(Signal("leader", agent_index, q, yd))
            elif kind == "leader_rate":
                out.append(Signal("leader_rate", agent_index, q, ca.jacobian(yd, t)))
            elif kind == "unobserved":  # D^q = Δf + d (− Γ⁻¹W*⊙Φ with an active network), (6)-(7)
                stars = {q: W_star[(agent_index, q)]} if (agent_index, q) in W_star else {}
                out.append(Signal("unobserved", agent_index, q,
                                  true_disturbance(design, agent, (q,), stars).call([t, w[lay.x]])[0]))
            else:
                raise ValueError(f"bounded_signals: unknown perturbation {kind!r}")
    return out
