"""Finishing CasADi's C text: warning-free C99 and true single precision, in one place.

CasADi's ``casadi_real = "float"`` only changes the type name: literals stay double
(``a11=(2.*a11);``) and libm calls stay double (``exp``), so a float build still
computes in double (123 ``-Wdouble-promotion`` warnings in the paper's controller) and
a single-precision FPU falls back to software double emulation. No CodeGenerator
option changes that (casadi 3.8.2: ``with_header``, ``casadi_real``, ``casadi_int``,
``avoid_stack``, ``thread_safe``, ``main``, ``cpp``, ``prefix``, ``verbose`` were tried),
so :func:`finish_source` rewrites the generated text:

- every function parameter the body does not use gets a ``(void)name;`` statement
  (``-Wunused-parameter``: ``iw``, ``w``, ``mem`` of CasADi's evaluation functions);
- with ``real = "float"`` every floating literal ``L`` of the code (never of a comment)
  becomes ``MASCOT_F(L)`` and every call of a C99 libm function ``f(`` becomes
  ``MASCOT_M(f)(``. :data:`PRECISION_BLOCK`, inserted after ``#include <math.h>``,
  defines ``MASCOT_F(x)`` as ``x##f`` (a float literal) and ``MASCOT_M(f)`` as
  ``f##f`` (``expf``, ``sqrtf``, ...); compiled with ``-DMASCOT_REAL_DOUBLE
  -Dcasadi_real=double`` (the closed-loop simulator of a float project) the same file
  is exactly the double code again.

The double text is unchanged except for the ``(void)`` statements, so the double
controller stays bit-identical to CasADi. Comments keep CasADi's words; the result is
checked to be ASCII.
"""

from __future__ import annotations

import re

__all__ = ["finish_source", "PRECISION_BLOCK", "LIBM", "is_ascii"]

#: C99 <math.h> functions CasADi may call (the float variant is the name + "f").
LIBM = ("acos", "acosh", "asin", "asinh", "atan", "atan2", "atanh", "cbrt", "ceil", "copysign", "cos", "cosh",
        "erf", "erfc", "exp", "exp2", "expm1", "fabs", "fdim", "floor", "fma", "fmax", "fmin", "fmod", "hypot",
        "log", "log10", "log1p", "log2", "pow", "round", "sin", "sinh", "sqrt", "tan", "tanh", "trunc")

PRECISION_BLOCK = """
/* mascot: precision of the arithmetic (mascot codegen --float). Literals are MASCOT_F(...) and libm
 * calls MASCOT_M(f)(...): single precision (2.f, expf, ...) by default; -DMASCOT_REAL_DOUBLE
 * -Dcasadi_real=double compiles this file as the double code. */
#ifndef MASCOT_F
#ifdef MASCOT_REAL_DOUBLE
#define MASCOT_F(x) x
#define MASCOT_M(fn) fn
#else
#define MASCOT_F(x) x##f
#define MASCOT_M(fn) fn##f
#endif
#endif
"""

_COMMENT = re.compile(r"(/\*.*?\*/|//[^\n]*|\"(?:\\.|[^\"\\])*\")", re.DOTALL)
_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_CALL = re.compile(r"(?<![\w.>])(" + "|".join(sorted(LIBM, key=len, reverse=True)) + r")\s*\(")
_DEF = re.compile(r"^[A-Za-z_][\w ]*?[\w*]\s*\**\s*(\w+)\(([^()]*)\)\s*\{", re.M)
_PARAM = re.compile(r"(\w+)\s*(?:\[[^\]]*\])?\s*$")


def _code_parts(text: str, fn) -> str:
    """Apply ``fn`` to the code between comments and string literals."""
    out, at = [], 0
    for m in _COMMENT.finditer(text):
        out.append(fn(text[at:m.start()]))
        out.append(m.group(0))
        at = m.end()
    out.append(fn(text[at:]))
    return "".join(out)


def _single(code: str) -> str:
    lines = []
    for line in code.split("\n"):
        if line.lstrip().startswith("#"):  # preprocessor lines: no arithmetic
            lines.append(line)
            continue
        line = _LITERAL.sub(lambda m: f"MASCOT_F({m.group(1)})", line)
        lines.append(_CALL.sub(lambda m: f"MASCOT_M({m.group(1)})(", line))
    return "\n".join(lines)


def _void_unused(text: str) -> str:
    """Insert ``(void)p;`` after the opening brace of every definition whose body never uses ``p``."""
    out, at = [], 0
    for m in _DEF.finditer(text):
        end = text.find("\n}", m.end())
        body = _COMMENT.sub(" ", text[m.end():end if end >= 0 else len(text)])
        names = []
        for p in m.group(2).split(","):
            p = p.strip()
            if not p or p == "void":
                continue
            pm = _PARAM.search(p)
            if pm and not re.search(rf"\b{pm.group(1)}\b", body):
                names.append(pm.group(1))
        out.append(text[at:m.end()])
        if names:
            out.append(" " + " ".join(f"(void){n};" for n in names))
        at = m.end()
    out.append(text[at:])
    return "".join(out)


def is_ascii(text: str) -> bool:
    """True if ``text`` is 7-bit ASCII."""
    return all(ord(ch) < 128 for ch in text)


def finish_source(text: str, real: str) -> str:
    """The generated C ``text`` made warning-free and, for ``real = "float"``, single precision.

    Parameters
    ----------
    text : str
        A CasADi-generated ``.c`` file.
    real : {"double", "float"}
        The file's ``casadi_real``.

    Returns
    -------
    str
        The finished text (see the module docstring).
    """
    text = _void_unused(text)
    if real == "float":
        text = _code_parts(text, _single)
        text = text.replace("#include <math.h>\n", "#include <math.h>\n" + PRECISION_BLOCK, 1)
    if not is_ascii(text):
        raise ValueError("codegen: generated C text is not ASCII")
    return text
