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

__all__ = ["num", "num_math", "matrix", "expression", "GREEK", "prose", "plain", "house_style", "sentence", "value_text", "num_column"]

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


# ---------------------------------------------------------------- prose with pseudo-TeX
_MODS = "ᵢⱼᵀ⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺"
_GREEK_WORD = "|".join(sorted((g.capitalize() for g in GREEK), key=len, reverse=True)) + "|" + \
    "|".join(sorted(GREEK, key=len, reverse=True))
_BASE = rf"(?:{_GREEK_WORD}|[A-Za-zΑ-Ωα-ωϖϑϕ𝓛])[{_MODS}]*"
_SCRIPT = rf"[_^](?:\{{[^{{}}$#\\\"]{{1,12}}\}}|[A-Za-z0-9ℓα-ωϖ]+)[{_MODS}]*"
_ATOM = re.compile(rf"(?<![A-Za-z0-9_.])(?P<atom>{_BASE}(?:{_SCRIPT})+)")
_CODE = re.compile(r"`([^`]+)`")
_OPS = {"min", "max", "inf", "sup", "det", "exp", "log"}
_ASCII = (("<=", "≤"), (">=", "≥"), ("!=", "≠"), (" -> ", " → "))
_NBSP_UNIT = re.compile(r"(?<=\d) (%|s\b|rad\b|N·m)")


def _script(body: str) -> str:
    """One sub- or superscript's body as Typst math (letters spaced, words upright)."""
    body = body.strip("{}")
    if body in _OPS or re.fullmatch(r"[0-9]+", body) or len(body) == 1:
        return body
    if re.fullmatch(r"[A-Za-z]{4,}", body):
        return f'"{body}"'
    chars = [("T" if ch == "T" and k == len(body) - 1 and len(body) > 1 else ch) for k, ch in enumerate(body)]
    return " ".join(c for c in chars if c != " ")


_MOD_MAP = {"ᵢ": ("_", "i"), "ⱼ": ("_", "j"), "ᵀ": ("^", "T"), "⁻": ("^", "−"), "⁺": ("^", "+"),
            **{c: ("^", str(k)) for k, c in enumerate("⁰¹²³⁴⁵⁶⁷⁸⁹")}}


def _atom_math(atom: str) -> str:
    m = re.match(_BASE, atom)
    base, rest = m.group(0), atom[m.end():]
    parts: dict[str, list[str]] = {"_": [], "^": []}
    letters = base.rstrip(_MODS)
    for ch in base[len(letters):]:
        kind, v = _MOD_MAP[ch]
        parts[kind].append(v)
    for sm in re.finditer(rf"([_^])(\{{[^}}]*\}}|[A-Za-z0-9ℓα-ωϖ]+)([{_MODS}]*)", rest):
        parts[sm.group(1)].append(_script(sm.group(2)))
        for ch in sm.group(3):
            kind, v = _MOD_MAP[ch]
            parts[kind].append(v)
    out = letters
    for kind in ("_", "^"):
        if parts[kind]:
            body = " ".join(parts[kind]).replace("− ", "−")
            out += kind + (body if len(body) == 1 or body in _OPS else f"({body})")
    return out


_E_NUMBER = re.compile(r"(?<![\w.])([-−]?)(\d+(?:\.\d+)?)[eE]([+-]?\d+)(?![\w.])")
_ASCII_MINUS = re.compile(r"(?<![\w)\]}|'’.])-(?=\.?\d)")
_TIMES = re.compile(r"(?<=\d) x (?=\d)")
_WORDS = {"kappa": "κ", "pi": "π", "lambda": "λ", "Gamma": "Γ", "rho": "ρ", "Upsilon": "Υ"}
_WORD = re.compile(r"(?<![\w.\[-])(" + "|".join(_WORDS) + r")(?![\w.\]-])")  # not in --pi-max, a.pi, [pi]


def _times_ten(m: re.Match) -> str:
    sign, mant, exp = m.group(1), m.group(2), int(m.group(3))
    power = "10" + str(exp).translate(_SUPERSCRIPT)
    body = power if float(mant) == 1 else f"{mant} × {power}"
    return (MINUS if sign else "") + body


def house_style(text: str) -> str:
    """Tool-written text in the report's house style (docs/report-style.md).

    e-notation becomes ``m × 10ⁿ``, a hyphen before a number a true minus sign, ``6 x 6``
    ``6 × 6`` and the Greek names the CLI spells out (``kappa``, ``pi``) their letters.

    >>> house_style("M = 2.234e+08, kappa -1399, tolerance 1e-12, Q = I (6 x 6)")
    'M = 2.234 × 10⁸, κ −1399, tolerance 10⁻¹², Q = I (6 × 6)'
    >>> house_style("raise --pi-max to 1e3 (analysis.pi)")
    'raise --pi-max to 10³ (analysis.pi)'
    """
    text = _E_NUMBER.sub(_times_ten, text)
    text = _ASCII_MINUS.sub(MINUS, text).replace(" - ", f" {MINUS} ")
    text = _TIMES.sub(" × ", text)
    return _WORD.sub(lambda m: _WORDS[m.group(1)], text)


def value_text(v, number=None) -> str:
    """A value as a design file writes it (nested lists of numbers), each number through ``number``.

    ``number`` defaults to :func:`num` with 4 significant digits (the PDF); the CLI passes its own.

    >>> value_text([[100.0, 100.0]]), value_text(2.0), value_text([[6.78, 11.4921]])
    ('[[100, 100]]', '2', '[[6.78, 11.49]]')
    """
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value_text(x, number) for x in v) + "]"
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return (number or (lambda x: num(float(x), 4)))(v)
    return str(v)


def sentence(text: str) -> str:
    """A tool-written fragment as a sentence: a capital first letter and a full stop.

    >>> sentence("terms ≤ 0: observer")
    'Terms ≤ 0: observer.'
    """
    text = text.strip()
    return text[:1].upper() + text[1:] + ("" if text.endswith((".", "!", "?")) else ".")


def plain(text: str) -> str:
    """Text for the PDF: the house style, ASCII relations as symbols, a number and its unit never split."""
    for a, b in _ASCII:
        text = text.replace(a, b)
    return _NBSP_UNIT.sub("\u00a0\\1", house_style(text))


def prose(text: str) -> list[dict[str, str]]:
    """Tool-written prose as segments the template typesets: ``t`` text, ``m`` math, ``c`` code.

    Pseudo-TeX identifiers (``K_i^2``, ``λ_min``, ``k^{qℓ}``, ``Upsilon_i^1``) become Typst
    math, backtick spans code, ``<=`` ≤. Math segments hold only letters, digits, ``_``,
    ``^``, parentheses, spaces and quoted words, so no text can run Typst code.

    >>> prose("needs K_i^2 <= 1")
    [{'t': 'needs '}, {'m': 'K_i^2'}, {'t': ' ≤ 1'}]
    >>> prose("run `mascot synth`")
    [{'t': 'run '}, {'c': 'mascot synth'}]
    """
    out: list[dict[str, str]] = []
    pos = 0
    for cm in _CODE.finditer(text):
        out += _math_split(text[pos:cm.start()])
        out.append({"c": cm.group(1)})
        pos = cm.end()
    out += _math_split(text[pos:])
    return [seg for seg in out if seg.get("t", seg.get("m", seg.get("c"))) != ""]


def _math_split(text: str) -> list[dict[str, str]]:
    out: list[dict[str, str]] = []
    pos = 0
    for am in _ATOM.finditer(text):
        out.append({"t": plain(text[pos:am.start()])})
        out.append({"m": _atom_math(am.group("atom"))})
        pos = am.end()
    out.append({"t": plain(text[pos:])})
    return out


def num_column(values, digits: int = 4) -> list[str]:
    """Numbers of one table column in one notation: all plain, or all ``m × 10ⁿ`` when any needs it.

    >>> num_column([1.5, 0.00002])
    ['1.5 × 10⁰', '2 × 10⁻⁵']
    >>> num_column([1.5, 250])
    ['1.5', '250']
    """
    xs = [None if v is None or not math.isfinite(float(v)) else float(v) for v in values]
    big = any(x is not None and x != 0 and not (1e-3 <= abs(x) < 1e5) for x in xs)
    if not big:
        return [num(x, digits) for x in xs]
    out = []
    for x in xs:
        if x is None:
            out.append("—")
        elif x == 0:
            out.append("0")
        else:
            mant, exp = f"{x:.{digits - 1}e}".split("e")
            mant = mant.rstrip("0").rstrip(".")
            out.append(f"{mant} × 10{str(int(exp)).translate(_SUPERSCRIPT)}".replace("-", MINUS))
    return out
