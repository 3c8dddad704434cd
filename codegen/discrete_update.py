"""The one-step discrete update of a controller, for targets without an ODE solver.

``<ctrl>_step(x, xn[, yd], xi, h) -> (u, xi_next)``:

- ``u`` is the control law evaluated at the start of the step, (x, xn, yd, ξ), to be
  held over [t, t + h) (zero-order hold);
- ``xi_next`` is one classical RK4 step (Kutta 1901; Hairer, Nørsett, Wanner, *Solving
  ODE I*, Table 1.2) of the internal dynamics ξ̇ = g(x, xn, yd, ξ) with the measured
  x, xn and yd held at their sampled values:
  k1 = g(ξ), k2 = g(ξ + h/2 k1), k3 = g(ξ + h/2 k2), k4 = g(ξ + h k3),
  ξ⁺ = ξ + h/6 (k1 + 2 k2 + 2 k3 + k4).

Accuracy: for the held inputs the step has local error O(h⁵) (global O(h⁴));
:func:`update_accuracy` measures it against 64 substeps of h/64. Holding x, xn, yd
over the step adds an O(h) difference from the continuous-time controller (the
inputs move within the step), the usual sample-and-hold error of a digital
implementation. RK4 is stable for the internal modes when h |λ| < 2.78 for every
eigenvalue λ of ∂ξ̇/∂ξ (:func:`internal_rate`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["METHOD", "RK4_STABILITY", "update_expressions", "update_accuracy", "internal_rate"]

METHOD = "classical RK4 of the internal dynamics, measurements held (zero-order hold)"
#: The real-axis stability limit of classical RK4, h |λ| < 2.785.
RK4_STABILITY = 2.785


def _symbols(fun: ca.Function) -> list:
    return [ca.SX.sym(fun.name_in(k), fun.sparsity_in(k)) for k in range(fun.n_in())]


def _rk4(g, xi, h, substeps: int = 1):
    dt = h / substeps
    for _ in range(substeps):
        k1 = g(xi)
        k2 = g(xi + (dt / 2) * k1)
        k3 = g(xi + (dt / 2) * k2)
        k4 = g(xi + dt * k3)
        xi = xi + (dt / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
    return xi


def update_expressions(fun: ca.Function, substeps: int = 1) -> tuple[list, list, list[str], list[str]]:
    """Inputs, outputs and their names of the step Function of controller ``fun``."""
    ins = _symbols(fun)
    h = ca.SX.sym("h")
    measured = ins[:-1]
    u, _ = fun.call(ins)

    def g(xi):
        return fun.call([*measured, xi])[1]

    xi_next = _rk4(g, ins[-1], h, substeps)
    return [*ins, h], [u, xi_next], [*fun.name_in(), "h"], ["u", "xi_next"]


def update_accuracy(fun: ca.Function, inputs: list[np.ndarray], h: float) -> float:
    """Max over ``inputs`` of |ξ⁺(h) − ξ⁺(64 × h/64)| / max(1, |ξ|, |ξ⁺|), the local error of one step.

    ``inputs``: the step's inputs without h, each of shape (size, K).
    """
    one = ca.Function("mascot_update_one", *update_expressions(fun)[:2])
    fine = ca.Function("mascot_update_fine", *update_expressions(fun, 64)[:2])
    K = inputs[0].shape[1]
    hs = np.full((1, K), float(h))
    a = np.asarray(one.map(K)(*inputs, hs)[1])
    b = np.asarray(fine.map(K)(*inputs, hs)[1])
    if a.size == 0:
        return 0.0
    scale = np.maximum(1.0, np.maximum(np.abs(inputs[-1]).max(axis=0), np.abs(b).max(axis=0)))
    return float((np.abs(a - b).max(axis=0) / scale).max())


def internal_rate(fun: ca.Function, point: list[np.ndarray]) -> float:
    """max |λ| of ∂ξ̇/∂ξ at ``point`` (the controller's inputs), 0 without internal states."""
    ins = _symbols(fun)
    if ins[-1].numel() == 0:
        return 0.0
    J = ca.Function("mascot_internal_jac", ins, [ca.jacobian(fun.call(ins)[1], ins[-1])])
    return float(np.abs(np.linalg.eigvals(np.asarray(J(*point)))).max())
