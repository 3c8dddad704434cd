"""The closed loop of N agents: plant (1) + controller, assembled over the graph.

:func:`build_closed_loop` returns a :class:`ClosedLoop`: one CasADi right-hand side
``rhs(t, w) -> dw`` for the whole network and the layout of ``w``, plus a Function
of the signals the simulation reports. Per-agent controller and plant Functions are
built once per distinct agent (:mod:`.agent`), and the network-wide RHS calls them,
so its size grows with N and the number of edges, not with N².
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["AgentLayout", "ClosedLoop", "build_closed_loop"]


@dataclass(frozen=True)
class AgentLayout:
    """Where agent i's quantities sit in the closed-loop state ``w``.

    Attributes
    ----------
    x : slice
        x_i = [x_i^1; ...; x_i^n] (n m values).
    eta : dict of int to slice
        q -> η_i^q = [η^{q1}; ...; η^{qr}] (m r values), observer subsystems.
    W : dict of int to slice
        q -> Ŵ_i^q = [Ŵ_{i1}^q; ...; Ŵ_{im}^q] (m ι values), network subsystems.
    alpha_bar : dict of int to slice
        q -> ᾱ_i^q (m values), q = 1..n-1 (the DSC filter states of (19)).
    """

    x: slice
    eta: dict[int, slice] = field(default_factory=dict)
    W: dict[int, slice] = field(default_factory=dict)
    alpha_bar: dict[int, slice] = field(default_factory=dict)


@dataclass(frozen=True)
class ClosedLoop:
    """The network-wide closed loop of one design, variant and switch setting.

    Attributes
    ----------
    rhs : casadi.Function
        ``rhs(t, w) -> dw``: scalar t, column w of length ``size``.
    signals : casadi.Function
        ``signals(t, w) -> (y, yd, z1, u)``: y (N m: every y_i = x_i^1 stacked),
        yd (m: y^d(t)), z1 (N m: every z_i^1 of (16)), u (N s: every u_i).
    w0 : ndarray
        The initial state: the design's x_i(0) and the documented initial
        internal states (η(0) with D̂(0) = 0, Ŵ(0) = 0, ᾱ(0) = α(0) of (19)).
    size : int
        Length of w.
    layout : tuple of AgentLayout
        One per agent, in order.
    variant : str
    observer, network : bool
        Whether the HODO and the RBF network are active.
    """

    rhs: ca.Function
    signals: ca.Function
    w0: np.ndarray
    size: int
    layout: tuple[AgentLayout, ...]
    variant: str
    observer: bool
    network: bool


def build_closed_loop(design, variant: str | None = None, *, observer: bool = True, network: bool = True) -> ClosedLoop:
    """Build the closed loop of ``design`` (see :class:`ClosedLoop`)."""
    raise NotImplementedError("being written")
