"""The true dynamics (1) of one agent: known F, G plus uncertainty and disturbance.

.. math::

    \\dot x^q = F^q + G^q x^{q+1} + \\Delta f^q + d^q \\ (q < n), \\qquad
    \\dot x^n = F^n + G^n u + \\Delta f^n + d^n

F^q, G^q come from :func:`mascot.design.agent_models.build_model` with the agent's parameters;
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

Disturbances as inputs
----------------------
With ``disturbance_input=True`` :func:`plant_function` takes d = [d^1; ...; d^n] as an
input instead of the design's expressions (the python-control export,
:mod:`mascot.simulate.control_systems`); :func:`disturbance_function` evaluates the
design's d^q, so that feeding it back reproduces the design's plant.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eq. (1).
"""

from __future__ import annotations

import functools
import hashlib

import casadi as ca

from mascot.design.resolved import AgentSpec, Design

from mascot.design.expressions import names_in, parse_vector
from mascot.design.agent_models import AgentModelSX, build_model, expression_names, model_expressions

__all__ = ["plant_function", "plant_parameters", "disturbance_function"]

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


def plant_function(design: Design, agent: AgentSpec, *, runtime: bool = False,
                   disturbance_input: bool = False) -> ca.Function:
    """The right-hand side of (1) for one agent.

    Parameters
    ----------
    design : Design
    agent : AgentSpec
        One of ``design.agents``.
    runtime : bool
        Keep :func:`plant_parameters` symbolic, as the input ``p`` (in that order).
    disturbance_input : bool
        Take d = [d^1; ...; d^n] (n m values) as the last input ``d`` in place of the
        design's disturbance expressions (Δf stays the design's).

    Returns
    -------
    casadi.Function
        ``mascot_plant_<hash>(t[1], x[n m], u[s]) -> (xdot[n m])``, x = [x^1; ...; x^n];
        with ``runtime``, ``(t, x, u, p[len(plant_parameters)]) -> (xdot)``; with
        ``disturbance_input``, ``d[n m]`` follows as the last input.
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
    disturbance = {} if disturbance_input else agent.disturbance
    key = (sysm.model, sysm.order, sysm.dim, sysm.inputs, sysm.F, sysm.G, fixed, runtime, names,
           tuple(sorted(agent.uncertainty.items())), tuple(sorted(disturbance.items())), disturbance_input)
    if key in _CACHE:
        return _CACHE[key]
    n, m, s = sysm.order, sysm.dim, sysm.inputs
    model = build_model(sysm.model, n, m, s, agent.parameters, sysm.F, sysm.G, key="system")
    t, u, p = ca.SX.sym("t"), ca.SX.sym("u", s), ca.SX.sym("p", len(names))
    d = ca.SX.sym("d", n * m) if disturbance_input else None
    symbolic = {name: p[k] for k, name in enumerate(names)}
    rows = []
    for q in range(1, n + 1):
        extra = ca.SX.zeros(m, 1)
        for what, table in (("uncertainty", agent.uncertainty), ("disturbance", disturbance)):
            if q in table:
                extra = extra + _expression(agent, model, what, q, table[q], {**symbolic, "t": t})
        if d is not None:
            extra = extra + d[(q - 1) * m:q * m]
        drive = u if q == n else model.x[q]
        rows.append(model.F[q - 1] + ca.mtimes(model.G[q - 1], drive) + extra)  # (1)
    x = ca.vertcat(*model.x)
    name = "mascot_plant_" + hashlib.sha1(repr(key).encode()).hexdigest()[:12]
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    ins, labels = ([t, x, u, p], ["t", "x", "u", "p"]) if runtime else ([t, x, u], ["t", "x", "u"])
    if d is not None:
        ins, labels = [*ins, d], [*labels, "d"]
    _CACHE[key] = ca.Function(name, ins, [ca.vertcat(*rows)], labels, ["xdot"])
    return _CACHE[key]


def _expression(agent: AgentSpec, model: AgentModelSX, what: str, q: int, texts: tuple[str, ...],
                scalars: dict) -> ca.SX:
    """Δf^q or d^q of ``agent`` (``what``: ``"uncertainty"`` or ``"disturbance"``) in the model's states."""
    return parse_vector(texts, scalars={**agent.parameters, **scalars}, vectors=expression_names(model.x, q),
                        key=f"agents[{agent.index}].{what}.{q}", length=model.x[q - 1].shape[0])


def disturbance_function(design: Design, agent: AgentSpec) -> ca.Function:
    """The design's disturbances of one agent, d = [d^1; ...; d^n] (absent q: 0).

    Returns
    -------
    casadi.Function
        ``mascot_disturbance(t[1], x[n m]) -> (d[n m])``: with it as the ``d`` input,
        ``plant_function(..., disturbance_input=True)`` equals :func:`plant_function`.
    """
    sysm = design.system
    n, m = sysm.order, sysm.dim
    model = build_model(sysm.model, n, m, sysm.inputs, agent.parameters, sysm.F, sysm.G, key="system")
    t = ca.SX.sym("t")
    rows = [_expression(agent, model, "disturbance", q, agent.disturbance[q], {"t": t})
            if q in agent.disturbance else ca.SX.zeros(m, 1) for q in range(1, n + 1)]
    return ca.Function("mascot_disturbance", [t, ca.vertcat(*model.x)], [ca.vertcat(*rows)], ["t", "x"], ["d"])
