"""The closed loop's Jacobian for the compiled Rosenbrock method, generated per agent kind.

The linearly implicit method of ``simulate/compiled/templates/rosenbrock_*.h (mascot_ros.h)`` needs, once per step, the
Jacobian J = ∂f/∂w of the whole closed-loop right-hand side w' = f(t, w) and its time
derivative f_t = ∂f/∂t (the method's γ_i h f_t terms: the leader y^d(t) and the
disturbances d(t) make f non-autonomous). Row block i of f is agent i's own
[ẋ_i; ξ̇_i] (plant (1) driven by u_i, and the controller's ξ̇_i), and it depends on w
only through x_i, ξ_i and the neighbour outputs y_j = x_j^1 (the CSR table of
``mascot_network.h``). So J is assembled from one small CasADi Jacobian per agent:

.. math::

    J_i = \\frac{\\partial [\\dot x_i; \\dot\\xi_i]}{\\partial [x_i; \\xi_i; y_{j_1}; \\dots; y_{j_d}]},
    \\qquad
    f_{t,i} = \\frac{\\partial [\\dot x_i; \\dot\\xi_i]}{\\partial t}
              + \\frac{\\partial [\\dot x_i; \\dot\\xi_i]}{\\partial y^d} \\dot y^d(t)

generated with its sparsity (``<prefix>_jac<k>``, one Function per distinct pair of
controller and plant: the paper example has 3, a 1000-agent ring 2), and
``<prefix>_leader_dot`` (t) -> (ẏ^d). ``mascot_ros.h`` scatters the nonzeros of every
agent's J_i into one sparse matrix over the fixed pattern it builds at start-up, so the
generated code does not grow with N (the same rule as the right-hand side). The
alternative, CasADi's jacobian of the network-wide MX ``rhs``, would generate one call
per agent (a file and a compile time that grow with N) and is only used as the test's
reference.
"""

from __future__ import annotations

import casadi as ca

from mascot.codegen import naming
from mascot.codegen.project_spec import CodegenSpec

__all__ = ["jacobian_kinds", "jacobian_expressions", "leader_dot_expressions", "register_jacobians", "JAC_INPUTS",
           "JAC_OUTPUTS"]

#: Inputs and outputs of every ``<prefix>_jac<k>`` (yd, ydot are unused by unpinned agents).
JAC_INPUTS = ("t", "x", "xi", "xn", "yd", "ydot", "p")
JAC_OUTPUTS = ("J", "ft")


def jacobian_kinds(spec: CodegenSpec) -> tuple[list[int], list[int]]:
    """(kind k per agent (1-based), first agent (0-based) of each kind); a kind is a distinct (controller, plant)."""
    kind_of, firsts, seen = [], [], {}
    for i in range(spec.N):
        key = (spec.agent_ctrl[i], spec.agent_plant[i])
        if key not in seen:
            seen[key] = len(firsts) + 1
            firsts.append(i)
        kind_of.append(seen[key])
    return kind_of, firsts


def jacobian_expressions(spec: CodegenSpec, agent: int) -> tuple[list, list, list[str], list[str]]:
    """(inputs, outputs, input names, output names) of the Jacobian Function of ``agent``'s kind (0-based agent).

    Inputs :data:`JAC_INPUTS`: t, x_i (n m), ξ_i, the neighbour outputs (d m, the CSR order),
    y^d (m), ẏ^d (m), the plant's runtime parameters p_i. Outputs: J (sparse,
    (n m + nξ) x (n m + nξ + d m), columns [x_i; ξ_i; y_j...]) and f_t (dense, n m + nξ).
    """
    cs = spec.controllers[spec.agent_ctrl[agent] - 1]
    plant = spec.plants[spec.agent_plant[agent] - 1].function
    ctrl = cs.controller
    nx, m = spec.n * spec.m, spec.m
    deg = spec.row_ptr[agent + 1] - spec.row_ptr[agent]
    t, x, xi = ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("xi", cs.nxi)
    xn, yd, ydot = ca.SX.sym("xn", deg * m), ca.SX.sym("yd", m), ca.SX.sym("ydot", m)
    p = ca.SX.sym("p", plant.size1_in(3))
    u, dxi = ctrl.function(*([x, xn] + ([yd] if ctrl.pinned else []) + [xi]))
    f = ca.vertcat(plant(t, x, u, p), dxi)
    J = ca.jacobian(f, ca.vertcat(x, xi, xn))
    ft = ca.jacobian(f, t)
    if ctrl.pinned:
        ft = ft + ca.mtimes(ca.jacobian(f, yd), ydot)
    return [t, x, xi, xn, yd, ydot, p], [J, ca.densify(ft)], list(JAC_INPUTS), list(JAC_OUTPUTS)


def leader_dot_expressions(spec: CodegenSpec) -> tuple[list, list, list[str], list[str]]:
    """(t) -> (ydot): the time derivative of the leader y^d(t)."""
    t = ca.SX.sym("t")
    yd = spec.leader(t)
    return [t], [ca.densify(ca.jacobian(yd, t))], ["t"], ["ydot"]


def register_jacobians(reg, spec: CodegenSpec) -> None:
    """Register every kind's ``<prefix>_jac<k>`` and ``<prefix>_leader_dot`` in the model file (double)."""
    _, firsts = jacobian_kinds(spec)
    for k, i in enumerate(firsts, start=1):
        reg.register(naming.MODEL_FILE, naming.jac_name(spec.prefix, k), *jacobian_expressions(spec, i))
    reg.register(naming.MODEL_FILE, naming.leader_dot_name(spec.prefix), *leader_dot_expressions(spec))
