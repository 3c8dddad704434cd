r"""Sound enclosures of CasADi SX Functions over boxes: interval arithmetic, instruction by instruction.

:func:`enclose` evaluates an SX :class:`casadi.Function` on intervals: every input
nonzero is an interval [lo, hi] (a batch of K of them at once), and every output comes
back as an interval that contains the value of the Function at every point of the
input box. It walks the Function's algorithm (``n_instructions``, ``instruction_id``,
``instruction_input``, ``instruction_output``, ``instruction_constant``) and applies to
each operation its interval extension:

* ``+ − × ÷``, squares, negation and comparisons in numpy floating point, each bound
  moved outward by one unit in the last place (``numpy.nextafter``): IEEE 754 rounds
  these operations correctly, so the exact result of the bounds lies within one ulp of
  the computed one;
* ``exp log sqrt sin cos tan asin acos atan sinh cosh tanh asinh acosh atanh erf expm1
  log1p`` and powers at their interval endpoints (or, for sin and cos, on a ball) with
  python-flint's arb ball arithmetic (``flint.arb``), which returns rigorous balls;
  monotonicity and the extrema (cos at 2kπ, cosh at 0, ...) give the bounds;
* anything undefined somewhere in the box (a division by an interval containing 0, the
  logarithm or square root of one reaching below 0, tan across a pole) gives
  (−∞, ∞): the enclosure stays true, it only stops saying anything.

An operation this module does not know raises :class:`EnclosureError`; callers treat
that as "no enclosure" (so nothing is certified on it), never as a value.

Interval arithmetic overestimates where a variable appears twice (x·x − x over [−1, 1]
gives [−2, 2], the true range being [−1/4, 2]); :func:`mean_value_bound` bounds
the norm of a vector Function over an ellipsoid more tightly by the mean value theorem
with an interval Jacobian.

Why our own walker (and not python-flint alone): arb's balls are symmetric, so an
interval [0, 10¹⁵] of time is a ball of radius 5·10¹⁴ on which arb's exp(−t) comes back
as ±10¹³⁵¹⁹⁴; intervals with endpoints evaluated by arb keep exp(−t) in [e^{−10¹⁵}, 1].
numpy vectorises the batch (one walk of the algorithm for many boxes).

References
----------
R. E. Moore, R. B. Kearfott, M. J. Cloud, *Introduction to Interval Analysis*, SIAM (2009),
ch. 4-6 (natural interval extensions, the mean value form); F. Johansson, "Arb: efficient
arbitrary-precision midpoint-radius interval arithmetic", IEEE Trans. Computers 66 (2017).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["EnclosureError", "Box", "enclose", "norm_bound", "mean_value_bound", "upper_norm2"]


class EnclosureError(ValueError):
    """The Function holds an operation that has no interval extension here."""


@dataclass(frozen=True)
class Box:
    """A batch of K intervals per entry: ``lo`` and ``hi`` of shape (n, K) (lo ≤ hi; ±inf allowed)."""

    lo: np.ndarray
    hi: np.ndarray

    @staticmethod
    def of(lo, hi) -> "Box":
        lo, hi = np.atleast_2d(np.asarray(lo, dtype=float)), np.atleast_2d(np.asarray(hi, dtype=float))
        if lo.ndim == 2 and lo.shape[0] == 1 and np.asarray(hi).ndim == 1:
            lo, hi = lo.T, hi.T
        if lo.shape != hi.shape:
            raise ValueError(f"Box: lo {lo.shape} and hi {hi.shape} differ")
        if not np.all(lo <= hi):
            raise ValueError("Box: lo > hi somewhere")
        return Box(lo, hi)

    @staticmethod
    def point(x) -> "Box":
        x = np.asarray(x, dtype=float).reshape(-1, 1)
        return Box(x.copy(), x.copy())

    @property
    def magnitude(self) -> np.ndarray:
        """max(|lo|, |hi|) per entry: a bound on |x|."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))


_INF = math.inf
_PI_LO = float(np.nextafter(math.pi, 0))
_PI_HI = float(np.nextafter(math.pi, 4))


def _down(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.where(np.isnan(x), -_INF, np.nextafter(x, -_INF))


def _up(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.where(np.isnan(x), _INF, np.nextafter(x, _INF))


def _everything(shape) -> tuple[np.ndarray, np.ndarray]:
    return np.full(shape, -_INF), np.full(shape, _INF)


def _arb_bound(fn, x: np.ndarray, upper: bool) -> np.ndarray:
    """Rigorous lower (or upper) bounds of ``fn`` at the points x, elementwise, with python-flint's arb."""
    from flint import arb

    out = np.empty_like(x, dtype=float)
    for k, v in enumerate(x.ravel()):
        if math.isinf(v) or math.isnan(v):
            out.flat[k] = np.nan
            continue
        b = fn(arb(float(v)))
        if not b.is_finite():
            out.flat[k] = _INF if upper else -_INF
            continue
        e = b.upper() if upper else b.lower()
        f = float(e)
        out.flat[k] = float(np.nextafter(f, _INF)) if upper else float(np.nextafter(f, -_INF))
    return out


def _monotone(fn, lo: np.ndarray, hi: np.ndarray, limits: tuple[float, float] = (-_INF, _INF),
              increasing: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A monotone function on [lo, hi]: its values at the endpoints, ``limits`` = (its limit at −∞, at +∞)."""
    at_minus, at_plus = limits
    if increasing:
        L = np.where(lo == -_INF, at_minus, _arb_bound(fn, lo, upper=False))
        U = np.where(hi == _INF, at_plus, _arb_bound(fn, hi, upper=True))
    else:
        L = np.where(hi == _INF, at_plus, _arb_bound(fn, hi, upper=False))
        U = np.where(lo == -_INF, at_minus, _arb_bound(fn, lo, upper=True))
    return np.where(np.isnan(L), -_INF, L), np.where(np.isnan(U), _INF, U)


def _mul(al, ah, bl, bh):
    with np.errstate(invalid="ignore", over="ignore"):
        c = np.stack([al * bl, al * bh, ah * bl, ah * bh])
    bad = np.isnan(c).any(axis=0)  # 0 × inf: anything
    lo, hi = _down(np.nanmin(np.where(np.isnan(c), _INF, c), axis=0)), _up(np.nanmax(np.where(np.isnan(c), -_INF, c),
                                                                                    axis=0))
    return np.where(bad, -_INF, lo), np.where(bad, _INF, hi)


def _div(al, ah, bl, bh):
    zero = (bl <= 0) & (bh >= 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        il, ih = _down(1.0 / bh), _up(1.0 / bl)
    lo, hi = _mul(al, ah, il, ih)
    return np.where(zero, -_INF, lo), np.where(zero, _INF, hi)


def _sq(al, ah):
    with np.errstate(over="ignore"):
        a2, b2 = al * al, ah * ah
    zero = (al <= 0) & (ah >= 0)
    lo = np.where(zero, 0.0, _down(np.minimum(a2, b2)))
    return np.maximum(lo, 0.0), _up(np.maximum(a2, b2))


def _sin_cos(which: str, lo, hi):
    from flint import arb

    out_lo, out_hi = np.full(lo.shape, -1.0), np.full(lo.shape, 1.0)
    for k in range(lo.size):
        a, b = lo.flat[k], hi.flat[k]
        if not (math.isfinite(a) and math.isfinite(b)) or b - a >= 6.3:
            continue
        ball = arb((a + b) / 2, (b - a) / 2 * (1 + 1e-15) + 1e-300)  # a ball that holds [a, b]
        v = ball.sin() if which == "sin" else ball.cos()
        out_lo.flat[k] = max(-1.0, float(np.nextafter(float(v.lower()), -_INF)))
        out_hi.flat[k] = min(1.0, float(np.nextafter(float(v.upper()), _INF)))
    return out_lo, out_hi


def _tan(lo, hi):
    from flint import arb

    out_lo, out_hi = _everything(lo.shape)
    for k in range(lo.size):
        a, b = lo.flat[k], hi.flat[k]
        if not (math.isfinite(a) and math.isfinite(b)):
            continue
        # a pole (k + 1/2)π inside [a, b]: no bound
        if math.floor(a / math.pi - 0.5 - 1e-12) != math.floor(b / math.pi - 0.5 + 1e-12):
            continue
        out_lo.flat[k] = float(np.nextafter(float(arb(a).tan().lower()), -_INF))
        out_hi.flat[k] = float(np.nextafter(float(arb(b).tan().upper()), _INF))
    return out_lo, out_hi


def _domain(lo, hi, low: float, high: float, fn, limits=None, increasing=True, open_low=False):
    """A monotone function defined on [low, high] (open at low when ``open_low``): outside it, everything."""
    bad = (lo < low) | (hi > high) | ((lo <= low) if open_low else False)
    L, U = _monotone(fn, np.clip(lo, low, high), np.clip(hi, low, high), limits, increasing)
    return np.where(bad, -_INF, L), np.where(bad, _INF, U)


def _pow(al, ah, bl, bh):
    """x^y: exact integer exponents (a degenerate y) by cases, else exp(y log x) for x > 0."""
    from flint import arb

    lo, hi = _everything(al.shape)
    for k in range(al.size):
        a, b, c, d = al.flat[k], ah.flat[k], bl.flat[k], bh.flat[k]
        if c == d and float(c).is_integer() and abs(c) <= 1e6:
            n = int(c)
            if n == 0:
                lo.flat[k] = hi.flat[k] = 1.0
                continue
            if n < 0 and a <= 0 <= b:
                continue
            corners = [arb(a) ** n, arb(b) ** n] if math.isfinite(a) and math.isfinite(b) else None
            if corners is None:
                continue
            vals_lo = [float(v.lower()) for v in corners]
            vals_hi = [float(v.upper()) for v in corners]
            low, high = min(vals_lo), max(vals_hi)
            if n % 2 == 0 and n > 0 and a <= 0 <= b:
                low = 0.0
            lo.flat[k], hi.flat[k] = float(np.nextafter(low, -_INF)), float(np.nextafter(high, _INF))
            continue
        if not (a > 0 and math.isfinite(b) and math.isfinite(c) and math.isfinite(d)):
            continue
        vals = [arb(x) ** arb(y) for x in (a, b) for y in (c, d)]  # monotone in each argument for x > 0
        lo.flat[k] = float(np.nextafter(min(float(v.lower()) for v in vals), -_INF))
        hi.flat[k] = float(np.nextafter(max(float(v.upper()) for v in vals), _INF))
    return lo, hi


def _atan2(yl, yh, xl, xh):
    from flint import arb

    lo, hi = np.full(yl.shape, -_PI_HI), np.full(yl.shape, _PI_HI)
    for k in range(yl.size):
        a, b, c, d = yl.flat[k], yh.flat[k], xl.flat[k], xh.flat[k]
        if not all(map(math.isfinite, (a, b, c, d))) or (c <= 0 and a <= 0 <= b):  # the branch cut or the origin
            continue
        vals = [arb.atan2(arb(y), arb(x)) for y in (a, b) for x in (c, d)]  # no cut inside: extrema at corners
        lo.flat[k] = float(np.nextafter(min(float(v.lower()) for v in vals), -_INF))
        hi.flat[k] = float(np.nextafter(max(float(v.upper()) for v in vals), _INF))
    return lo, hi


def _cosh(lo, hi):
    zero = (lo <= 0) & (hi >= 0)
    mag_lo = np.where(zero, 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    mag_hi = np.maximum(np.abs(lo), np.abs(hi))
    return _monotone(lambda v: v.cosh(), mag_lo, mag_hi, (1.0, _INF))


def _hull(al, ah, bl, bh):
    return np.minimum(al, bl), np.maximum(ah, bh)


def _truth(lo, hi, surely_true, surely_false):
    return np.where(surely_true, 1.0, np.where(surely_false, 0.0, 0.0)), np.where(surely_false, 0.0, 1.0)


def _unary(op: int, a: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = a
    if op == ca.OP_ASSIGN:
        return lo, hi
    if op == ca.OP_NEG:
        return -hi, -lo
    if op == ca.OP_SQ:
        return _sq(lo, hi)
    if op == ca.OP_TWICE:
        return _down(2 * lo), _up(2 * hi)
    if op == ca.OP_INV:
        return _div(np.ones_like(lo), np.ones_like(hi), lo, hi)
    if op == ca.OP_FABS:
        zero = (lo <= 0) & (hi >= 0)
        return np.where(zero, 0.0, np.minimum(np.abs(lo), np.abs(hi))), np.maximum(np.abs(lo), np.abs(hi))
    if op == ca.OP_SIGN:
        return np.sign(lo), np.sign(hi)
    if op == ca.OP_FLOOR:
        return np.floor(lo), np.floor(hi)
    if op == ca.OP_CEIL:
        return np.ceil(lo), np.ceil(hi)
    if op == ca.OP_NOT:
        return _truth(lo, hi, (lo == 0) & (hi == 0), (lo > 0) | (hi < 0))
    if op == ca.OP_EXP:
        return _monotone(lambda v: v.exp(), lo, hi, (0.0, _INF))
    if op == ca.OP_EXPM1:
        return _monotone(lambda v: v.expm1(), lo, hi, (-1.0, _INF))
    if op == ca.OP_LOG:
        return _domain(lo, hi, 0.0, _INF, lambda v: v.log(), (-_INF, _INF), open_low=True)
    if op == ca.OP_LOG1P:
        return _domain(lo, hi, -1.0, _INF, lambda v: v.log1p(), (-_INF, _INF), open_low=True)
    if op == ca.OP_SQRT:
        return _domain(lo, hi, 0.0, _INF, lambda v: v.sqrt(), (0.0, _INF))
    if op in (ca.OP_SIN, ca.OP_COS):
        return _sin_cos("sin" if op == ca.OP_SIN else "cos", lo, hi)
    if op == ca.OP_TAN:
        return _tan(lo, hi)
    if op == ca.OP_ASIN:
        return _domain(lo, hi, -1.0, 1.0, lambda v: v.asin())
    if op == ca.OP_ACOS:
        return _domain(lo, hi, -1.0, 1.0, lambda v: v.acos(), increasing=False)
    if op == ca.OP_ATAN:
        return _monotone(lambda v: v.atan(), lo, hi, (-_PI_HI / 2, _PI_HI / 2))
    if op == ca.OP_SINH:
        return _monotone(lambda v: v.sinh(), lo, hi, (-_INF, _INF))
    if op == ca.OP_COSH:
        return _cosh(lo, hi)
    if op == ca.OP_TANH:
        return _monotone(lambda v: v.tanh(), lo, hi, (-1.0, 1.0))
    if op == ca.OP_ASINH:
        return _monotone(lambda v: v.asinh(), lo, hi, (-_INF, _INF))
    if op == ca.OP_ACOSH:
        return _domain(lo, hi, 1.0, _INF, lambda v: v.acosh(), (0.0, _INF))
    if op == ca.OP_ATANH:
        return _domain(lo, hi, -1.0, 1.0, lambda v: v.atanh(), (-_INF, _INF), open_low=True)
    if op == ca.OP_ERF:
        return _monotone(lambda v: v.erf(), lo, hi, (-1.0, 1.0))
    raise EnclosureError(f"no interval extension of CasADi operation {op}")


def _binary(op: int, a, b):
    (al, ah), (bl, bh) = a, b
    if op == ca.OP_ADD:
        with np.errstate(invalid="ignore", over="ignore"):
            return _down(al + bl), _up(ah + bh)
    if op == ca.OP_SUB:
        with np.errstate(invalid="ignore", over="ignore"):
            return _down(al - bh), _up(ah - bl)
    if op == ca.OP_MUL:
        return _mul(al, ah, bl, bh)
    if op == ca.OP_DIV:
        return _div(al, ah, bl, bh)
    if op in (ca.OP_POW, ca.OP_CONSTPOW):
        return _pow(al, ah, bl, bh)
    if op == ca.OP_FMIN:
        return np.minimum(al, bl), np.minimum(ah, bh)
    if op == ca.OP_FMAX:
        return np.maximum(al, bl), np.maximum(ah, bh)
    if op == ca.OP_ATAN2:
        return _atan2(al, ah, bl, bh)
    if op == ca.OP_HYPOT:
        s_lo, s_hi = _binary(ca.OP_ADD, _sq(al, ah), _sq(bl, bh))
        return _unary(ca.OP_SQRT, (s_lo, s_hi))
    if op == ca.OP_LT:
        return _truth(al, ah, ah < bl, al >= bh)
    if op == ca.OP_LE:
        return _truth(al, ah, ah <= bl, al > bh)
    if op == ca.OP_EQ:
        return _truth(al, ah, (al == ah) & (bl == bh) & (al == bl), (ah < bl) | (al > bh))
    if op == ca.OP_NE:
        return _truth(al, ah, (ah < bl) | (al > bh), (al == ah) & (bl == bh) & (al == bl))
    if op == ca.OP_AND:
        t = ((al > 0) | (ah < 0)) & ((bl > 0) | (bh < 0))
        f = ((al == 0) & (ah == 0)) | ((bl == 0) & (bh == 0))
        return _truth(al, ah, t, f)
    if op == ca.OP_OR:
        t = (al > 0) | (ah < 0) | (bl > 0) | (bh < 0)
        f = (al == 0) & (ah == 0) & (bl == 0) & (bh == 0)
        return _truth(al, ah, t, f)
    if op == ca.OP_IF_ELSE_ZERO:  # a ? b : 0
        surely = (al > 0) | (ah < 0)
        never = (al == 0) & (ah == 0)
        lo, hi = _hull(bl, bh, np.zeros_like(bl), np.zeros_like(bh))
        return np.where(surely, bl, np.where(never, 0.0, lo)), np.where(surely, bh, np.where(never, 0.0, hi))
    if op == ca.OP_COPYSIGN:
        mag_hi = np.maximum(np.abs(al), np.abs(ah))
        return -mag_hi, mag_hi
    raise EnclosureError(f"no interval extension of CasADi operation {op}")


_UNARY = {ca.OP_ASSIGN, ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE, ca.OP_INV, ca.OP_FABS, ca.OP_SIGN, ca.OP_FLOOR, ca.OP_CEIL,
          ca.OP_NOT, ca.OP_EXP, ca.OP_EXPM1, ca.OP_LOG, ca.OP_LOG1P, ca.OP_SQRT, ca.OP_SIN, ca.OP_COS, ca.OP_TAN,
          ca.OP_ASIN, ca.OP_ACOS, ca.OP_ATAN, ca.OP_SINH, ca.OP_COSH, ca.OP_TANH, ca.OP_ASINH, ca.OP_ACOSH,
          ca.OP_ATANH, ca.OP_ERF}


def enclose(fun: ca.Function, inputs: Sequence[Box]) -> list[Box]:
    """The outputs of the SX Function ``fun`` over the input boxes (one :class:`Box` per input, K boxes each).

    Parameters
    ----------
    fun : casadi.Function
        An SX Function (``fun.is_a("SXFunction")``; expand an MX Function first).
    inputs : sequence of Box
        Per input, lo and hi of shape (nnz of the input, K).

    Returns
    -------
    list of Box
        Per output, (nnz, K): every value of the output on the boxes lies inside.

    Raises
    ------
    EnclosureError
        An operation without an interval extension, or the wrong number or sizes of boxes.
    """
    if not fun.is_a("SXFunction"):
        raise EnclosureError(f"{fun.name()} is not an SX Function (expand it)")
    if len(inputs) != fun.n_in():
        raise EnclosureError(f"{fun.name()} takes {fun.n_in()} inputs, {len(inputs)} boxes given")
    K = max(b.lo.shape[1] for b in inputs) if inputs else 1
    ins = []
    for j, b in enumerate(inputs):
        if b.lo.shape[0] != fun.nnz_in(j):
            raise EnclosureError(f"input {j} of {fun.name()} has {fun.nnz_in(j)} entries, the box {b.lo.shape[0]}")
        ins.append((np.broadcast_to(b.lo, (b.lo.shape[0], K)), np.broadcast_to(b.hi, (b.hi.shape[0], K))))
    outs = [Box(np.zeros((fun.nnz_out(j), K)), np.zeros((fun.nnz_out(j), K))) for j in range(fun.n_out())]
    reg: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        i_in, i_out = fun.instruction_input(k), fun.instruction_output(k)
        if op == ca.OP_INPUT:
            lo, hi = ins[i_in[0]]
            reg[i_out[0]] = (lo[i_in[1]].copy(), hi[i_in[1]].copy())
        elif op == ca.OP_OUTPUT:
            lo, hi = reg[i_in[0]]
            outs[i_out[0]].lo[i_out[1]], outs[i_out[0]].hi[i_out[1]] = lo, hi
        elif op == ca.OP_CONST:
            c = float(fun.instruction_constant(k))
            reg[i_out[0]] = (np.full(K, c), np.full(K, c))
        elif op in _UNARY:
            reg[i_out[0]] = _unary(op, reg[i_in[0]])
        else:
            reg[i_out[0]] = _binary(op, reg[i_in[0]], reg[i_in[1]])
    return outs


def norm_bound(box: Box) -> np.ndarray:
    """An upper bound of the Euclidean norm over each of the K boxes, (K,): √Σ max(|lo|, |hi|)², rounded up."""
    with np.errstate(over="ignore"):
        return _up(np.sqrt(_up(np.sum(_up(box.magnitude ** 2), axis=0))))


def upper_norm2(A: np.ndarray) -> float:
    """An upper bound of the spectral norm ‖A‖₂: LAPACK's largest singular value, enlarged by its error bound.

    The computed σ_max of a backward-stable SVD is within a small multiple of n·ε·‖A‖₂ of
    the exact one; mascot adds 64·n·ε·‖A‖_F (‖A‖_F ≥ ‖A‖₂) and returns at most ‖A‖_F.
    """
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return 0.0
    if not np.all(np.isfinite(A)):
        return _INF
    fro = float(np.sqrt(np.sum(A * A))) * (1 + 4 * np.finfo(float).eps * A.size)
    s = float(np.linalg.norm(A, 2))
    return float(min(fro, s + 64 * max(A.shape) * np.finfo(float).eps * fro))


def mean_value_bound(value_at_zero: Box, jacobian: Box, shape: tuple[int, int], R: np.ndarray,
                     radius: float) -> float:
    """An upper bound of |s(ξ)| over {ξ = R ζ : |ζ| ≤ radius}, by the mean value theorem.

    s(ξ) = s(0) + J(θξ) ξ for some θ ∈ [0, 1] per component, so with J(θξ) inside the
    interval matrix ``jacobian`` (its enclosure over a box that holds the ellipsoid, shape
    (rows, cols), column-major as CasADi's dense Jacobian) and s(0) inside
    ``value_at_zero``: |s(ξ)| ≤ ‖s(0)‖ + (‖J_c R‖₂ + ‖J_r |R|‖₂) · radius, J_c and J_r the
    midpoint and radius matrices (|(J − J_c) R ζ| ≤ J_r |R| |ζ| entrywise).
    """
    rows, cols = shape
    lo = jacobian.lo[:, 0].reshape(cols, rows).T
    hi = jacobian.hi[:, 0].reshape(cols, rows).T
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return _INF
    Jc = (lo + hi) / 2
    Jr = _up(np.maximum(hi - Jc, Jc - lo))
    s0 = float(norm_bound(value_at_zero)[0])
    return float(_up(np.array(s0 + (upper_norm2(Jc @ R) + upper_norm2(Jr @ np.abs(R))) * radius * (1 + 1e-12)))[()])
