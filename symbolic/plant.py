"""The true dynamics (1) of one agent: known F, G plus uncertainty and disturbance.

.. math::

    \\dot x^q = F^q + G^q x^{q+1} + \\Delta f^q + d^q \\ (q < n), \\qquad
    \\dot x^n = F^n + G^n u + \\Delta f^n + d^n

F^q, G^q come from :func:`mascot.design.models.build_model` with the agent's parameters;
:math:`\\Delta f^q` and :math:`d^q` are the agent's expressions (absent: 0), parsed with
:func:`mascot.design.expressions.parse_vector` (scalars t and the agent's parameters,
vectors x1..xq). The controller never sees Δf or d.

Runtime parameters
------------------
A parameter that neither the model's F, G nor the leader uses can only enter Δf and
d, that is the plant alone (:func:`plant_parameters`). With ``runtime=True``
:func:`plant_function` keeps those parameters symbolic, as a fourth input ``p``: the
generated C simulator then reads their values (and the initial states) at run time, so
designs that differ only there share one compiled simulator (docs/codegen.md).

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eq. (1).
"""

from __future__ import annotations

import functools
import hashlib

import casadi as ca

from mascot.design.model import AgentSpec, Design

from mascot.design.expressions import names_in, parse_vector
from mascot.design.models import build_model, expression_names, model_expressions

__all__ = ["plant_function", "plant_parameters"]

_CACHE: dict[tuple, ca.Function] = {}
_CACHE_SIZE = 256


def plant_parameters(design: Design, agent: AgentSpec) -> tuple[str, ...]:
    """The agent's parameters that only its plant uses (sorted): not in F, G nor the leader.

    Parameters
    ----------
    design : Design
    agent : AgentSpec
        One of ``design.agents``.

    Returns
    -------
    tuple of str
        Names of ``agent.parameters`` that only Δf^q and d^q can use; the controller
        (which sees F and G) and the leader do not depend on them.
    """
    sysm = design.system
    used = _model_and_leader_names(sysm.model, sysm.F, sysm.G, tuple(design.leader))
    return tuple(sorted(name for name in agent.parameters if name not in used))


@functools.lru_cache(maxsize=64)
def _model_and_leader_names(model: str, F: tuple, G: tuple, leader: tuple[str, ...]) -> frozenset[str]:
    """The names F, G and the leader use: once per design, not once per agent (N = 1000 parses)."""
    F, G = model_expressions(model, F, G)
    return names_in([e for v in F for e in v] + [e for mat in G for row in mat for e in row] + list(leader))


def plant_function(design: Design, agent: AgentSpec, *, runtime: bool = False) -> ca.Function:
    """The right-hand side of (1) for one agent.

    Parameters
    ----------
    design : Design
    agent : AgentSpec
        One of ``design.agents``.
    runtime : bool
        Keep :func:`plant_parameters` symbolic, as the input ``p`` (in that order).

    Returns
    -------
    casadi.Function
        ``mascot_plant_<hash>(t[1], x[n m], u[s]) -> (xdot[n m])``, x = [x^1; ...; x^n];
        with ``runtime``, ``(t, x, u, p[len(plant_parameters)]) -> (xdot)``.
        Agents with the same model, parameters, Δf and d share one Function object
        (with ``runtime``, whatever the values of the runtime parameters).

    Raises
    ------
    DesignError
        From the model or the expressions (already validated by the loader).
    """
    sysm = design.system
    names = plant_parameters(design, agent) if runtime else ()
    fixed = tuple(sorted((k, v) for k, v in agent.parameters.items() if k not in names))
    key = (sysm.model, sysm.order, sysm.dim, sysm.inputs, sysm.F, sysm.G, fixed, runtime, names,
           tuple(sorted(agent.uncertainty.items())), tuple(sorted(agent.disturbance.items())))
    if key in _CACHE:
        return _CACHE[key]
    n, m, s = sysm.order, sysm.dim, sysm.inputs
    model = build_model(sysm.model, n, m, s, agent.parameters, sysm.F, sysm.G, key="system")
    t, u, p = ca.SX.sym("t"), ca.SX.sym("u", s), ca.SX.sym("p", len(names))
    at = f"agents[{agent.index}]"
    symbolic = {name: p[k] for k, name in enumerate(names)}
    rows = []
    for q in range(1, n + 1):
        scalars = {**agent.parameters, **symbolic, "t": t}
        vectors = expression_names(model.x, q)
        extra = ca.SX.zeros(m, 1)
        for what, table in (("uncertainty", agent.uncertainty), ("disturbance", agent.disturbance)):
            if q in table:
                extra = extra + parse_vector(table[q], scalars=scalars, vectors=vectors,
                                             key=f"{at}.{what}.{q}", length=m)
        drive = u if q == n else model.x[q]
        rows.append(model.F[q - 1] + ca.mtimes(model.G[q - 1], drive) + extra)  # (1)
    x = ca.vertcat(*model.x)
    name = "mascot_plant_" + hashlib.sha1(repr(key).encode()).hexdigest()[:12]
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    ins, labels = ([t, x, u, p], ["t", "x", "u", "p"]) if runtime else ([t, x, u], ["t", "x", "u"])
    _CACHE[key] = ca.Function(name, ins, [ca.vertcat(*rows)], labels, ["xdot"])
    return _CACHE[key]
