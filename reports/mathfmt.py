"""Formatting numbers, matrices and design expressions as Typst math.

Everything passed to the report template goes through here: numbers get a real minus
sign (U+2212), matrices become ``mat(...)`` and design-file expressions (already
validated by :mod:`mascot.design.expressions`) are re-walked from their syntax tree
into Typst math. User-chosen names (model parameters) are emitted as quoted text, so
nothing a design file contains is ever interpreted as Typst code.
"""

from __future__ import annotations

import ast
import math
import re

import numpy as np

__all__ = ["num", "num_math", "matrix", "expression", "GREEK"]

MINUS = "\u2212"

#: Names rendered as Greek letters when they appear in parameter names (``I_phi``).
GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda",
    "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega",
}
_SIMPLE = re.compile(r"^[A-Za-z]$")
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def num(x: float | None, digits: int = 6) -> str:
    """A number as text with ``digits`` significant digits and a real minus sign."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    text = f"{float(x):.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant} × 10{str(int(exp)).translate(_SUPERSCRIPT)}"
    return text.replace("-", MINUS)


def num_math(x: float | None, digits: int = 6) -> str:
    """A number as Typst math (``1.5 times 10^(-3)``)."""
    if x is None or not math.isfinite(float(x)):
        return "\"—\""
    text = f"{float(x):.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        return f"{mant.replace('-', MINUS)} times 10^({int(exp)})".replace("(-", f"({MINUS}")
    return text.replace("-", MINUS)


def matrix(M: np.ndarray, digits: int = 4, compact: bool = False) -> str:
    """A matrix as Typst math ``mat(a, b; c, d)`` (a column vector for 1-D input).

    With ``compact``, a multiple of the identity is written ``c I`` and a diagonal
    matrix ``diag(...)``, as the paper's Table 1 does.
    """
    A = np.atleast_2d(np.asarray(M, dtype=float))
    if np.asarray(M).ndim == 1:
        A = A.T
    elif compact and A.shape[0] == A.shape[1] and np.count_nonzero(A - np.diag(np.diag(A))) == 0:
        d = np.diag(A)
        if A.shape[0] == 1:
            return num_math(d[0], digits)
        if np.all(d == d[0]):
            return f"{num_math(d[0], digits)} I"
        return "op(\"diag\")(" + ", ".join(num_math(v, digits) for v in d) + ")"
    rows = [", ".join(num_math(v, digits) for v in row) for row in A]
    return "mat(" + "; ".join(rows) + ")"


def _name(name: str) -> str:
    base, _, sub = name.partition("_")

    def part(p: str) -> str:
        if p.lower() in GREEK:
            return p.lower() if p[0].islower() else p.capitalize()
        if _SIMPLE.match(p):
            return p
        return f'"{p}"' if re.fullmatch(r"[A-Za-z0-9]+", p) else '"?"'

    return part(base) + (f"_({part(sub)})" if sub else "")


_PREC = {ast.Add: 1, ast.Sub: 1, ast.Mult: 2, ast.Div: 2, ast.Pow: 4}


def _walk(node: ast.AST, parent: int = 0) -> str:
    if isinstance(node, ast.Expression):
        return _walk(node.body)
    if isinstance(node, ast.Constant):
        return num_math(node.value, 12)
    if isinstance(node, ast.Name):
        if node.id == "pi":
            return "pi"
        if node.id == "e":
            return "e"
        return _name(node.id)
    if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
        q = node.value.id[1:]
        idx = node.slice.value if isinstance(node.slice, ast.Constant) else "?"
        return f"x_({q},{idx})"
    if isinstance(node, ast.UnaryOp):
        inner = _walk(node.operand, 3)
        text = (MINUS if isinstance(node.op, ast.USub) else "+") + inner
        return f"({text})" if parent > 1 else text
    if isinstance(node, ast.BinOp):
        prec = _PREC[type(node.op)]
        if isinstance(node.op, ast.Div):
            return f"({_walk(node.left)})/({_walk(node.right)})"
        if isinstance(node.op, ast.Pow):
            text = f"{_walk(node.left, 5)}^({_walk(node.right)})"
        else:
            op = {ast.Add: " + ", ast.Sub: f" {MINUS} ", ast.Mult: " dot "}[type(node.op)]
            if isinstance(node.op, ast.Mult) and isinstance(node.left, ast.Constant) and not isinstance(
                node.right, ast.Constant
            ):
                op = " "  # 2 sin(t), 0.1 x_(2,0): juxtaposition as in the paper
            right = _walk(node.right, prec + (1 if isinstance(node.op, ast.Sub) else 0))
            text = _walk(node.left, prec) + op + right
        return f"({text})" if prec < parent else text
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        args = ", ".join(_walk(a) for a in node.args)
        f = node.func.id
        if f == "sqrt":
            return f"sqrt({args})"
        if f == "abs":
            return f"abs({args})"
        known = {"sin", "cos", "tan", "sinh", "cosh", "tanh", "exp", "log", "min", "max"}
        head = f if f in known else f'op("{f}")'
        return f"{head}({args})"
    return '"?"'


def expression(text: str | float) -> str:
    """A validated design expression as Typst math.

    Parameters
    ----------
    text : str or number
        An expression already accepted by :func:`mascot.design.expressions.parse_expression`.
    """
    if not isinstance(text, str):
        return num_math(float(text), 12)
    return _walk(ast.parse(text.strip(), mode="eval"))
