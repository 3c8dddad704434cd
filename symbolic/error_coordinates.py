r"""The coordinates of V (68) and the closed-loop state as a function of them: w = Ψ(t, ξ).

V of (68) is a quadratic form in the *error coordinates* ξ, not in the state w:

.. math::

    V = \tfrac12 E^T\mathcal L(\tilde L)E + \sum_i\Big(\sum_{q\ge2}\tfrac12|z_i^q|^2
        + \sum_{q<n}\tfrac12|\varepsilon_i^q|^2 + \sum_{net\ q}\tfrac12|\tilde W_i^q|^2
        + \sum_{obs\ q}\tilde{\mathcal D}_i^{qT}P_i^q\tilde{\mathcal D}_i^q\Big) = \tfrac12\xi^T\mathbf W\xi,

with E = X¹ − 1⊗y^d for the ``tracking`` variant and E = X¹ for the laws as printed
(:mod:`.lyapunov`). ξ has the layout of w (:class:`~.closed_loop.AgentLayout`): agent i's
x slot holds [E_i; z_i²; …; z_iⁿ], its η^q slot 𝒟̃_i^q = [D̃^{q,0}; …; D̃^{q,r−1}] (blocks of
m), its Ŵ^q slot W̃_i^q = W* − Ŵ, its ᾱ^q slot ε_i^q = ᾱ^q − α^q (65).

:func:`error_coordinates` inverts ξ(t, w) symbolically. The map is triangular (each
state follows from ξ and states before it), in this order:

1. x_i¹ = E_i + y^d(t) (tracking) or E_i; Ŵ_i^q = W*^q − W̃_i^q;
2. for q = 1..n−1: η_i^{q1} = D_i^q(t, x̄_i^q) − D̃_i^{q,0} − k^{q1}x_i^q (9), (14) where q is
   observed; α_i^q from the agent's controller (36), (45), (54) (it reads x̄^q, the
   neighbours' x¹, η^{q1}, Ŵ^q and ᾱ^{q−1}); ᾱ_i^q = α_i^q + ε_i^q (65);
   x_i^{q+1} = z_i^{q+1} + ᾱ_i^q (17);
3. η_i^{n1} as in 2 for q = n;
4. for ℓ = 2..r: η_i^{qℓ} = D_i^{q(ℓ−1)}(t, w) − D̃_i^{q,ℓ−1} − k^{qℓ}x_i^q, D^{(ℓ−1)} the
   total derivative along the closed loop, which by (10)-(12), (36)-(63) reads only
   η^{·,1..ℓ−1}.

Each step checks (``casadi.depends_on``) that what it reads is already known: a law that
breaks the order raises :class:`NotTriangular` instead of returning a wrong map.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (9)-(19),
(36)-(65), (68).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from mascot.design.resolved import Design

from .agent import controller_function
from .closed_loop import ClosedLoop, leader_function
from .lyapunov import LyapunovFunctions, true_disturbance
from .lyapunov_weights import lyapunov_weights

__all__ = ["NotTriangular", "ErrorCoordinates", "error_coordinates", "weight_matrix", "coordinate_names"]


class NotTriangular(ValueError):
    """The laws read a state that the order of :func:`error_coordinates` has not reconstructed yet."""


@dataclass(frozen=True, eq=False)
class ErrorCoordinates:
    """ξ and w = Ψ(t, ξ) for one closed loop.

    Attributes
    ----------
    t, xi : casadi.SX
        The symbols: time and ξ (``size`` entries, the layout of w).
    w : casadi.SX
        Ψ(t, ξ), the closed-loop state (``size`` entries).
    weight : ndarray (size, size)
        𝐖 with V = ½ ξᵀ𝐖ξ (block diagonal but for 𝓛(L̃) across the agents' E).
    tracking : bool
        E = X¹ − 1⊗y^d (else X¹).
    names : tuple of str
        A name per entry of ξ (:func:`coordinate_names`), e.g. ``"E_1 component 1"``.
    """

    t: ca.SX
    xi: ca.SX
    w: ca.SX
    weight: np.ndarray
    tracking: bool
    names: tuple[str, ...]
    size: int

    def function(self) -> ca.Function:
        """``Psi(t, xi) -> (w)`` as an SX Function."""
        return ca.Function("mascot_error_coordinates_psi", [self.t, self.xi], [self.w], ["t", "xi"], ["w"])


def _sx_rhs(loop: ClosedLoop) -> ca.Function:
    rhs = loop.rhs
    return rhs if rhs.is_a("SXFunction") else rhs.expand()


def error_coordinates(design: Design, loop: ClosedLoop, lyap: LyapunovFunctions) -> ErrorCoordinates:
    """Ψ of the module notes for ``loop`` (built from ``design`` as run), with W* and P of ``lyap``.

    Raises
    ------
    NotTriangular
        A law reads a state out of the order of the module notes.
    ValueError
        ``loop`` carries fault states (actuators): Theorem 1 has no V for them.
    """
    if any(lay.actuator is not None for lay in loop.layout):
        raise ValueError("error_coordinates: the loop carries actuator (fault) states; V of (68) has none")
    N, n, m = len(design.agents), design.system.order, design.system.dim
    tracking = loop.variant == "tracking"
    t, xi, ws = ca.SX.sym("t"), ca.SX.sym("xi", loop.size), ca.SX.sym("w", loop.size)
    known = np.zeros(loop.size, dtype=bool)
    W = [ws[k] for k in range(loop.size)]  # the state so far: known entries are expressions of (t, ξ)

    def current() -> ca.SX:
        return ca.vertcat(*W)

    def resolve(expr: ca.SX, what: str) -> ca.SX:
        """``expr`` (of t, w) with every known state substituted; it must read no other state."""
        out = ca.substitute(expr, ws, current())
        unknown = [k for k in range(loop.size) if not known[k]]
        if unknown and ca.depends_on(out, ca.vertcat(*[ws[k] for k in unknown])):
            raise NotTriangular(f"{what} reads states not reconstructed yet (the order of the module notes)")
        return out

    def assign(sl: slice, expr: ca.SX) -> None:
        for j, k in enumerate(range(sl.start, sl.stop)):
            W[k] = expr[j]
            known[k] = True

    yd = leader_function(design)(t)
    fits = {(f.agent, f.subsystem): f.W for f in lyap.fits}
    variants = [loop.variant] * N if loop.variant in ("tracking", "as-printed") else [a.variant for a in design.agents]
    ctrls = [controller_function(design, a, variant=v, observer=loop.observer, network=loop.network)
             for a, v in zip(design.agents, variants)]
    # 1. outputs and weights
    for agent, lay in zip(design.agents, loop.layout):
        e = xi[lay.x.start:lay.x.start + m]
        assign(slice(lay.x.start, lay.x.start + m), e + yd if tracking else e)
        for q, sl in lay.W.items():
            assign(sl, ca.DM(fits[(agent.index, q)]) - xi[sl])  # W̃ = W* − Ŵ

    def dist(agent, lay, q) -> ca.SX:
        star = {q: fits[(agent.index, q)]} if (agent.index, q) in fits else {}
        return true_disturbance(design, agent, (q,), star)(t, ws[lay.x])  # D^q(t, x̄^q), (6)-(7)

    def first_eta(agent, lay, q) -> None:
        if q not in lay.eta:
            return
        k1 = np.atleast_2d(agent.observer.gains[q][0])
        xq = ws[lay.x.start + (q - 1) * m:lay.x.start + q * m]
        sl = lay.eta[q]
        expr = dist(agent, lay, q) - xi[sl.start:sl.start + m] - ca.mtimes(ca.DM(k1), xq)  # (9), (14)
        assign(slice(sl.start, sl.start + m), resolve(expr, f"η_{agent.index}^{{{q}1}}"))

    # 2., 3. the chain q = 1..n
    for q in range(1, n + 1):
        for agent, lay, c in zip(design.agents, loop.layout, ctrls):
            first_eta(agent, lay, q)
        if q == n:
            break
        for agent, lay, c in zip(design.agents, loop.layout, ctrls):
            x_i = ws[lay.x]
            xn = ca.vertcat(*[ws[loop.layout[j - 1].x.start:loop.layout[j - 1].x.start + m] for j in c.neighbours]) \
                if c.neighbours else ca.SX(0, 1)
            inner = ws[lay.x.stop:lay.x.stop + c.layout.size]
            args = [x_i, xn, yd, inner] if c.pinned else [x_i, xn, inner]
            alpha = c.alpha(*args)[(q - 1) * m:q * m]  # (36), (45), (54)
            alpha = resolve(alpha, f"α_{agent.index}^{q}")
            sl = lay.alpha_bar[q]
            abar = alpha + xi[sl]  # (65): ᾱ = α + ε
            assign(sl, abar)
            xs = slice(lay.x.start + q * m, lay.x.start + (q + 1) * m)
            assign(xs, xi[xs] + abar)  # (17): x^{q+1} = z^{q+1} + ᾱ^q
    # 4. the higher estimates, along the closed loop
    rhs = _sx_rhs(loop)(t, ws)
    order = max((len(a.observer.gains[q]) for a, lay in zip(design.agents, loop.layout) for q in lay.eta), default=0)
    stacks = {}
    for agent, lay in zip(design.agents, loop.layout):
        for q in lay.eta:
            stacks[(agent.index, q)] = dist(agent, lay, q)
    for ell in range(2, order + 1):
        for agent, lay in zip(design.agents, loop.layout):
            for q, sl in lay.eta.items():
                gains = agent.observer.gains[q]
                if ell > len(gains):
                    continue
                prev = stacks[(agent.index, q)]
                D = ca.jacobian(prev, t) + ca.jtimes(prev, ws, rhs)  # D^{q(ℓ−1)}, total derivative
                stacks[(agent.index, q)] = D
                k = np.atleast_2d(gains[ell - 1])
                xq = ws[lay.x.start + (q - 1) * m:lay.x.start + q * m]
                block = slice(sl.start + (ell - 1) * m, sl.start + ell * m)
                expr = D - xi[block] - ca.mtimes(ca.DM(k), xq)  # (11), (14)
                assign(block, resolve(expr, f"η_{agent.index}^{{{q}{ell}}}"))
    if not known.all():
        missing = int(np.flatnonzero(~known)[0])
        raise NotTriangular(f"state entry {missing + 1} of w was never reconstructed")
    w = ca.substitute(current(), ws, current())  # no w symbol is left: each entry was resolved in order
    if ca.depends_on(w, ws):
        raise NotTriangular("Ψ still reads the state")
    return ErrorCoordinates(t, xi, w, weight_matrix(design, loop, lyap), tracking, coordinate_names(design, loop),
                            loop.size)




def coordinate_names(design: Design, loop: ClosedLoop) -> tuple[str, ...]:
    """A readable name per entry of ξ: ``"E_1 component 1"``, ``"z_2^2 component 3"``, ``"ε_1^1 component 1"``,
    ``"W̃_4^2 component 5"``, ``"D̃_3^2 component 2"`` (X for the laws as printed)."""
    m = design.system.dim
    names = [""] * loop.size
    E = "E" if loop.variant == "tracking" else "X"
    sup = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
    for lay, agent in zip(loop.layout, design.agents):
        a = agent.index
        for c in range(m):
            names[lay.x.start + c] = f"{E}_{a} component {c + 1}"
        for q in range(2, design.system.order + 1):
            for c in range(m):
                names[lay.x.start + (q - 1) * m + c] = f"z_{a}{str(q).translate(sup)} component {c + 1}"
        for table, symbol in ((lay.alpha_bar, "ε"), (lay.W, "W̃"), (lay.eta, "D̃")):
            for q, sl in table.items():
                for c, k in enumerate(range(sl.start, sl.stop)):
                    names[k] = f"{symbol}_{a}{str(q).translate(sup)} component {c + 1}"
    return tuple(names)


def weight_matrix(design: Design, loop: ClosedLoop, lyap: LyapunovFunctions) -> np.ndarray:
    """𝐖 of V = ½ξᵀ𝐖ξ (module notes), (size, size)."""
    weights = lyapunov_weights(design)  # the paper's (68), or a digraph's weighting (docs/check.md §4f)
    R, wt = weights.consensus, weights.agent
    m, n = design.system.dim, design.system.order
    Wm = np.zeros((loop.size, loop.size))
    for i, lay in enumerate(loop.layout):
        a = design.agents[i].index
        for j, other in enumerate(loop.layout):
            for c in range(m):
                Wm[lay.x.start + c, other.x.start + c] = R[i, j]  # (68): ½Eᵀ𝓛(L̃)E (digraph: ½EᵀL̃ᵀPL̃E)
        for k in range(lay.x.start + m, lay.x.start + n * m):
            Wm[k, k] = wt[i]  # ½|z^q|²
        for table in (lay.alpha_bar, lay.W):
            for sl in table.values():
                for k in range(sl.start, sl.stop):
                    Wm[k, k] = wt[i]  # ½|ε^q|², ½|W̃^q|²
        for q, sl in lay.eta.items():
            Wm[sl, sl] = 2 * wt[i] * np.asarray(lyap.P[(a, q)], dtype=float)  # D̃ᵀPD̃ = ½D̃ᵀ(2P)D̃
    return Wm
