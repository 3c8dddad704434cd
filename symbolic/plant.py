"""The true dynamics (1) of one agent: known F, G plus uncertainty and disturbance.

.. math::

    \\dot x^q = F^q + G^q x^{q+1} + \\Delta f^q + d^q \\ (q < n), \\qquad
    \\dot x^n = F^n + G^n u + \\Delta f^n + d^n

F^q, G^q come from :func:`mascot.symbolic.models.build_model` with the agent's parameters;
:math:`\\Delta f^q` and :math:`d^q` are the agent's expressions (absent: 0), parsed with
:func:`mascot.symbolic.expressions.parse_vector` (scalars t and the agent's parameters,
vectors x1..xq). The controller never sees Δf or d.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eq. (1).
"""

from __future__ import annotations

import hashlib

import casadi as ca

from mascot.design import AgentSpec, Design

from .expressions import parse_vector
from .models import build_model, expression_names

__all__ = ["plant_function"]

_CACHE: dict[tuple, ca.Function] = {}
_CACHE_SIZE = 256


def plant_function(design: Design, agent: AgentSpec) -> ca.Function:
    """The right-hand side of (1) for one agent.

    Parameters
    ----------
    design : Design
    agent : AgentSpec
        One of ``design.agents``.

    Returns
    -------
    casadi.Function
        ``mascot_plant_<hash>(t[1], x[n m], u[s]) -> (xdot[n m])``, x = [x^1; ...; x^n].
        Agents with the same model, parameters, Δf and d share one Function object.

    Raises
    ------
    DesignError
        From the model or the expressions (already validated by the loader).
    """
    sysm = design.system
    key = (sysm.model, sysm.order, sysm.dim, sysm.inputs, sysm.F, sysm.G, tuple(sorted(agent.parameters.items())),
           tuple(sorted(agent.uncertainty.items())), tuple(sorted(agent.disturbance.items())))
    if key in _CACHE:
        return _CACHE[key]
    n, m, s = sysm.order, sysm.dim, sysm.inputs
    model = build_model(sysm.model, n, m, s, agent.parameters, sysm.F, sysm.G, key="system")
    t, u = ca.SX.sym("t"), ca.SX.sym("u", s)
    at = f"agents[{agent.index}]"
    rows = []
    for q in range(1, n + 1):
        scalars = {**agent.parameters, "t": t}
        names = expression_names(model.x, q)
        extra = ca.SX.zeros(m, 1)
        for what, table in (("uncertainty", agent.uncertainty), ("disturbance", agent.disturbance)):
            if q in table:
                extra = extra + parse_vector(table[q], scalars=scalars, vectors=names,
                                             key=f"{at}.{what}.{q}", length=m)
        drive = u if q == n else model.x[q]
        rows.append(model.F[q - 1] + ca.mtimes(model.G[q - 1], drive) + extra)  # (1)
    x = ca.vertcat(*model.x)
    name = "mascot_plant_" + hashlib.sha1(repr(key).encode()).hexdigest()[:12]
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = ca.Function(name, [t, x, u], [ca.vertcat(*rows)], ["t", "x", "u"], ["xdot"])
    return _CACHE[key]
