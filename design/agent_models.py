"""Agent models of (1): the known functions F_i^q and G_i^q in CasADi SX.

A model is built per agent (its parameters may differ) on fresh state symbols
x^1..x^n (each m x 1). Built-in models are registered in :data:`BUILTIN_MODELS`;
``model = "expressions"`` reads F^q and G^q from the design file through the
whitelisting parser of :mod:`mascot.design.expressions`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca

from mascot.kernel.errors import DesignError
from .expressions import parse_matrix, parse_vector

__all__ = ["AgentModelSX", "BuiltinModel", "BUILTIN_MODELS", "build_model", "model_expressions", "state_symbols",
           "expression_names"]


@dataclass(frozen=True)
class AgentModelSX:
    """The known part of one agent's dynamics (1).

    Attributes
    ----------
    x : tuple of SX
        State symbols x^1..x^n, each m x 1.
    F : tuple of SX
        F^q(x-bar^q), each m x 1.
    G : tuple of SX
        G^q(x-bar^q): m x m for q < n, m x s for q = n.
    """

    x: tuple[ca.SX, ...]
    F: tuple[ca.SX, ...]
    G: tuple[ca.SX, ...]


def state_symbols(n: int, m: int) -> tuple[ca.SX, ...]:
    """Fresh symbols x1..xn, each an m x 1 SX column."""
    return tuple(ca.SX.sym(f"x{q}", m) for q in range(1, n + 1))


def expression_names(x: tuple[ca.SX, ...], q: int) -> dict[str, ca.SX]:
    """The state vectors an expression of subsystem q may use: x1..xq (x-bar^q)."""
    return {f"x{j}": x[j - 1] for j in range(1, q + 1)}


@dataclass(frozen=True)
class BuiltinModel:
    """A built-in model: dimensions, required (positive) parameters, and F^q, G^q as
    expressions in the design-file grammar (so the report can typeset them too)."""

    order: int
    dim: int
    inputs: int
    parameters: tuple[str, ...]
    F: tuple[tuple[str, ...], ...]
    G: tuple[tuple[tuple[str, ...], ...], ...]
    doc: str


#: Built-in models by name.
BUILTIN_MODELS: dict[str, BuiltinModel] = {
    # Jin et al. (2023), Section IV: quadrotor attitude, x^1 = (phi, theta, psi), x^2 their rates.
    "quadrotor_attitude": BuiltinModel(
        order=2,
        dim=3,
        inputs=3,
        parameters=("I_phi", "I_theta", "I_psi", "arm"),
        F=(
            ("0", "0", "0"),
            (
                "x2[1]*x2[2]*(I_theta - I_psi)/I_phi",
                "x2[0]*x2[2]*(I_psi - I_phi)/I_theta",
                "x2[1]*x2[0]*(I_phi - I_theta)/I_psi",
            ),
        ),
        G=(
            (("1", "0", "0"), ("0", "1", "0"), ("0", "0", "1")),
            (("arm/I_phi", "0", "0"), ("0", "arm/I_theta", "0"), ("0", "0", "arm/I_psi")),
        ),
        doc="Jin et al. (2023), Section IV: x1' = x2, x2' = F2(x2) + G2 u, "
        "G2 = diag(arm/I_phi, arm/I_theta, arm/I_psi)",
    ),
}


def model_expressions(model: str, F: tuple = (), G: tuple = ()) -> tuple[tuple, tuple]:
    """The F^q and G^q expressions of a model (built-in, or the design's own)."""
    if model == "expressions":
        return F, G
    spec = BUILTIN_MODELS[model]
    return spec.F, spec.G


def build_model(
    model: str,
    n: int,
    m: int,
    s: int,
    parameters: Mapping[str, float],
    F: tuple[tuple[str, ...], ...] = (),
    G: tuple[tuple[tuple[str, ...], ...], ...] = (),
    key: str = "system",
) -> AgentModelSX:
    """Build F^q and G^q for one agent.

    Parameters
    ----------
    model : str
        A name in :data:`BUILTIN_MODELS` or ``"expressions"``.
    n, m, s : int
        Order, dimension of x^q, number of inputs.
    parameters : mapping
        Model parameters (numbers), usable by name in expressions.
    F, G : tuples of str
        The expressions of ``model = "expressions"``.
    key : str
        Key path prefix for errors.

    Raises
    ------
    DesignError
        Unknown model, dimensions that do not match a built-in model, missing or
        non-positive parameters, bad expressions.
    """
    x = state_symbols(n, m)
    if model == "expressions":
        return _parse(x, n, m, s, parameters, F, G, key)
    spec = BUILTIN_MODELS.get(model)
    if spec is None:
        allowed = ", ".join(sorted([*BUILTIN_MODELS, "expressions"]))
        raise DesignError(f"unknown model {model!r} (allowed: {allowed})", key=f"{key}.model")
    for name, want, have in (("order", spec.order, n), ("dim", spec.dim, m), ("inputs", spec.inputs, s)):
        if want != have:
            raise DesignError(f"model {model!r} has {name} = {want}, found {have}", key=f"{key}.{name}")
    for name in spec.parameters:
        if name not in parameters:
            raise DesignError(
                f"model {model!r} needs parameter {name!r} (needs: {', '.join(spec.parameters)})",
                key=f"{key}.parameters",
            )
        if not parameters[name] > 0:
            raise DesignError(f"expected a number > 0, found {parameters[name]!r}", key=f"{key}.parameters.{name}")
    return _parse(x, n, m, s, parameters, spec.F, spec.G, key)


def _parse(x, n, m, s, parameters, F, G, key) -> AgentModelSX:
    Fq, Gq = [], []
    for q in range(1, n + 1):
        names = expression_names(x, q)
        Fq.append(parse_vector(F[q - 1], scalars=parameters, vectors=names, key=f"{key}.F.{q}", length=m))
        cols = s if q == n else m
        Gq.append(parse_matrix(G[q - 1], scalars=parameters, vectors=names, key=f"{key}.G.{q}", shape=(m, cols)))
    return AgentModelSX(x, tuple(Fq), tuple(Gq))
