"""Fixed-step integrators built as CasADi Functions.

:func:`rk4_step` turns a right-hand side ``rhs(t, w) -> dw`` into one classical
Runge-Kutta step; :func:`rk4_chunk` runs many steps inside one CasADi Function
(``mapaccum``, evaluated as a loop, never unrolled) and returns only every
``every``-th state, so a long simulation is a short Python loop over chunks.

The classical RK4 step of size h (Kutta 1901; Hairer, Nørsett, Wanner, *Solving
Ordinary Differential Equations I*, Table 1.2):

.. math::

    k_1 = f(t, w),\\ k_2 = f(t + h/2, w + h k_1/2),\\ k_3 = f(t + h/2, w + h k_2/2),\\
    k_4 = f(t + h, w + h k_3),\\ w^+ = w + h (k_1 + 2 k_2 + 2 k_3 + k_4)/6.

Every Function is named with the ``mascot_`` prefix (generated C names are not
prefixed, and ``mapaccum`` with N a power of ten returns odd names: each result is
wrapped in a Function of our own).
"""

from __future__ import annotations

import casadi as ca

__all__ = ["rk4_step", "rk4_chunk"]


def _check_rhs(rhs: ca.Function) -> int:
    if not isinstance(rhs, ca.Function) or rhs.n_in() != 2 or rhs.n_out() < 1:
        raise TypeError("rhs must be a casadi.Function (t, w) -> dw")
    if rhs.size_in(0) != (1, 1):
        raise ValueError(f"rhs input 0 (t) must be scalar, found {rhs.size_in(0)}")
    n = rhs.size1_in(1)
    if rhs.size_in(1) != (n, 1) or rhs.size_out(0) != (n, 1):
        raise ValueError(f"rhs must map a column w to dw of the same size, found {rhs.size_in(1)} -> {rhs.size_out(0)}")
    return n


def _rk4_expr(rhs: ca.Function, t, w, h: float):
    k1 = rhs(t, w)
    k2 = rhs(t + h / 2, w + (h / 2) * k1)
    k3 = rhs(t + h / 2, w + (h / 2) * k2)
    k4 = rhs(t + h, w + h * k3)
    return t + h, w + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_step(rhs: ca.Function, h: float) -> ca.Function:
    """One classical RK4 step as a Function ``mascot_rk4_step: (t, w) -> (t_next, w_next)``.

    Parameters
    ----------
    rhs : casadi.Function
        ``(t, w) -> dw``, t scalar, w a column.
    h : float
        The step, > 0.

    Returns
    -------
    casadi.Function
        An SX Function when ``rhs`` can be evaluated symbolically in SX (the step is
        then one flat expression graph, the fastest to evaluate), an MX Function of
        four calls of ``rhs`` otherwise.
    """
    n = _check_rhs(rhs)
    h = float(h)
    if not h > 0:
        raise ValueError(f"step h must be > 0, found {h}")
    for sym in (ca.SX, ca.MX):
        t, w = sym.sym("t"), sym.sym("w", n)
        try:
            t_next, w_next = _rk4_expr(rhs, t, w, h)
        except RuntimeError:  # rhs holds MX-only nodes: fall back to MX
            continue
        return ca.Function("mascot_rk4_step", [t, w], [t_next, w_next], ["t", "w"], ["t_next", "w_next"])
    raise RuntimeError("rhs could be evaluated neither in SX nor in MX")  # pragma: no cover


def rk4_chunk(rhs: ca.Function, h: float, steps: int, every: int = 1) -> ca.Function:
    """``steps`` RK4 steps in one Function, keeping every ``every``-th state.

    ``mascot_rk4_chunk: (t0, w0) -> (t, W)`` with ``t`` of shape 1 x K and ``W`` of
    shape n x K, K = steps / every: column k is the state after (k + 1) * every steps,
    at time t0 + (k + 1) * every * h. The initial state is not repeated.

    Decimation happens inside CasADi: an inner ``mapaccum`` of ``every`` steps is
    wrapped as one coarse step that keeps only its last column, and an outer
    ``mapaccum`` of K coarse steps collects the samples.

    Parameters
    ----------
    rhs : casadi.Function
        ``(t, w) -> dw``.
    h : float
        The step, > 0.
    steps : int
        Number of steps, a positive multiple of ``every``.
    every : int
        Keep one state every this many steps.
    """
    steps, every = int(steps), int(every)
    if every < 1 or steps < 1 or steps % every:
        raise ValueError(f"steps must be a positive multiple of every >= 1, found steps={steps}, every={every}")
    step = rk4_step(rhs, h)
    n = step.size1_in(1)
    t0, w0 = ca.MX.sym("t0"), ca.MX.sym("w0", n)
    if every == 1:
        coarse = step
    else:
        inner = step.mapaccum("mascot_rk4_inner", every, 2)
        t_all, w_all = inner(t0, w0)
        coarse = ca.Function(f"mascot_rk4_every{every}", [t0, w0], [t_all[:, -1], w_all[:, -1]],
                             ["t", "w"], ["t_next", "w_next"])
    samples = steps // every
    if samples == 1:
        t_s, w_s = coarse(t0, w0)
    else:
        t_s, w_s = coarse.mapaccum("mascot_rk4_outer", samples, 2)(t0, w0)
    return ca.Function("mascot_rk4_chunk", [t0, w0], [t_s, w_s], ["t0", "w0"], ["t", "W"])
