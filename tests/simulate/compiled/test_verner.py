"""``--method vern6``: Verner's 6(5) pair with its interpolant (simulate/compiled/verner_tableau.py, templates/verner.h).

References, each independent of the code under test:

- the tableau: Butcher's order conditions, one per rooted tree (Hairer, Norsett, Wanner, Solving ODE I,
  Sec. II.2), written out here from the trees and checked in exact rational arithmetic: sum_s b_s Phi_s(t) =
  1 / gamma(t) for every tree t up to the order, and for the continuous extension sum_s b_s(theta) Phi_s(t) =
  theta^|t| / gamma(t) as polynomials in theta;
- the compiled method: the closed-form solution y = sin t of the Prothero-Robinson problem
  (tests/support/_prothero.py), and on the paper example scipy's DOP853 (another high-order pair) at a tight
  tolerance on the CasADi right-hand side.
"""

from __future__ import annotations

import functools
import re
from fractions import Fraction

import numpy as np
import pytest

from mascot.design.loader import load_design
from mascot.simulate.compiled import verner_tableau as vt
from mascot.simulate.compiled.backend import simulate_c
from mascot.simulate.compiled.simulator_process import run_simulator
from mascot.symbolic.closed_loop import build_closed_loop
from _paths import ROOT
from _prothero import prothero_robinson_sim


@functools.lru_cache(maxsize=None)
def _trees(n: int) -> tuple:
    """Rooted trees with n vertices, each a sorted tuple of its children's (size, tree) pairs (37 up to 6)."""
    if n == 1:
        return ((),)

    def forests(rest: int, largest):
        if rest == 0:
            yield ()
            return
        for m in range(1, rest + 1):
            for t in _trees(m):
                if largest is None or (m, t) <= largest:
                    for more in forests(rest - m, (m, t)):
                        yield ((m, t),) + more

    return tuple(sorted({tuple(sorted(f, reverse=True)) for f in forests(n - 1, None)}))


def _gamma(tree) -> int:
    g = 1 + sum(m for m, _ in tree)
    for _, child in tree:
        g *= _gamma(child)
    return g


def _full_a() -> list[list[Fraction]]:
    S = vt.STAGES
    return [[Fraction(0)] * S] + [list(row) + [Fraction(0)] * (S - len(row)) for row in vt.A]


def _phi(tree, A) -> list[Fraction]:
    """Phi_s(t): the product over the root's children of (A Phi(child))_s; 1 for the one-vertex tree."""
    out = [Fraction(1)] * len(A)
    for _, child in tree:
        inner = _phi(child, A)
        out = [o * sum(a * x for a, x in zip(row, inner)) for o, row in zip(out, A)]
    return out


def _order(weights, A, up_to: int = 7) -> int:
    """The largest p with every order condition up to p met by ``weights``."""
    for n in range(1, up_to + 1):
        for t in _trees(n):
            if sum(b * x for b, x in zip(weights, _phi(t, A))) != Fraction(1, _gamma(t)):
                return n - 1
    return up_to


def test_tree_counts() -> None:
    """1, 1, 2, 4, 9, 20, 48 rooted trees of 1-7 vertices (OEIS A000081): the generator behind the checks."""
    assert [len(_trees(n)) for n in range(1, 8)] == [1, 1, 2, 4, 9, 20, 48]


def test_the_pair_is_of_order_6_with_a_5th_order_estimate() -> None:
    A = _full_a()
    assert all(sum(row) == c for row, c in zip(A, vt.C))  # c_s = sum_l a_sl
    b = list(A[8])  # stage 9 is evaluated at the 6th-order solution (FSAL)
    assert vt.C[7] == vt.C[8] == 1 and b[8] == 0
    assert _order(b, A) == 6
    b_hat = [x + (vt.B_TILDE[s] if s < 9 else 0) for s, x in enumerate(b)]  # B_TILDE = b_hat - b
    assert _order(b_hat, A) == 5


def test_the_interpolant_is_of_order_6_for_every_theta_and_ends_at_the_step() -> None:
    A = _full_a()
    assert [sum(r) for r in vt.R] == list(A[8])  # b_s(1) = b_s
    for n in range(1, 7):
        for t in _trees(n):
            phi = _phi(t, A)
            for p in range(1, 7):  # the theta^p coefficient of sum_s b_s(theta) Phi_s(t)
                want = Fraction(1, _gamma(t)) if p == n else Fraction(0)
                assert sum(r[p - 1] * x for r, x in zip(vt.R, phi)) == want, (t, p)


def test_the_header_is_the_rendering_of_the_fractions() -> None:
    """templates/verner_tableau.h is c_header() (regenerate it when the fractions change), and every double
    in it is the one nearest its fraction."""
    text = (ROOT / "simulate" / "compiled" / "templates" / "verner_tableau.h").read_text()
    assert text == vt.c_header()
    body = text.split("*/", 1)[1]
    numbers = [float(x) for x in re.findall(r"(?<![\w\[])-?\d[\d.]*(?:e-?\d+)?(?![\w\]])", body)]
    A = _full_a()[1:]
    fractions = [*vt.C, *(a for row in A for a in row[:11]), *vt.B_TILDE, *(r for row in vt.R for r in row)]
    assert len(numbers) == len(fractions) == 12 + 121 + 9 + 72
    for d, x in zip(numbers, fractions):  # the nearest double: no neighbour is closer
        assert all(abs(Fraction(d) - x) <= abs(Fraction(float(n)) - x)
                   for n in (np.nextafter(d, np.inf), np.nextafter(d, -np.inf)))


T = np.arange(101) * 0.1


def _pr(exe, tmp, method, rtol, every=0.1, samples=100):
    raw, _ = run_simulator(exe, tmp / "pr.bin", every, 1, samples, rtol=rtol, atol=rtol, method=method)
    assert raw.status == 0
    t = np.arange(samples + 1) * every
    return raw, float(np.abs(raw.w[:, 0] - np.sin(t)).max())


def test_vern6_meets_its_tolerance_and_steps_like_a_6th_order_pair(tmp_path) -> None:
    """Prothero-Robinson with lam = -1 (not stiff), y = sin t. The error stays within 10 rtol (measured 1.2e-7,
    3.1e-10, 2.2e-12 at 1e-6, 1e-8, 1e-10); a 100x tighter tolerance costs 100^(1/6) = 2.15x the steps for an
    error estimate of order 5 (measured 53 -> 107), against 100^(1/5) = 2.5x for Dormand-Prince's order 4
    (measured 84 -> 203)."""
    exe = prothero_robinson_sim(tmp_path, -1.0)
    for rtol in (1e-6, 1e-8, 1e-10):
        _, err = _pr(exe, tmp_path, "vern6", rtol)
        assert err <= 10 * rtol
    v8, v10 = _pr(exe, tmp_path, "vern6", 1e-8)[0], _pr(exe, tmp_path, "vern6", 1e-10)[0]
    d8, d10 = _pr(exe, tmp_path, "rk45", 1e-8)[0], _pr(exe, tmp_path, "rk45", 1e-10)[0]
    assert 1.8 <= v10.steps / v8.steps <= 2.3 < d10.steps / d8.steps


def test_the_dense_output_is_of_the_method_s_accuracy_between_steps(tmp_path) -> None:
    """Samples every 0.01 s: at rtol 1e-10 the steps are about 0.1 s, so nine samples in ten come from the
    interpolant; they stay within 10 rtol of sin t as the step ends do (a 4th-order interpolant would be off by
    about h^5 = 1e-5)."""
    exe = prothero_robinson_sim(tmp_path, -1.0)
    raw, err = _pr(exe, tmp_path, "vern6", 1e-10, every=0.01, samples=1000)
    assert raw.steps < 200 and err <= 1e-9


@pytest.mark.slow
def test_vern6_on_the_paper_example_agrees_with_scipy_dop853(tmp_path) -> None:
    """The first 0.1 s of the paper example (the fast start, where the rates race through the RBF centres), at
    rtol 1e-9: the compiled Verner run and scipy's DOP853 at rtol 1e-12 on the CasADi right-hand side agree to
    1e-8 of the trajectory's scale at every sample."""
    import casadi as ca
    from scipy.integrate import solve_ivp

    paper = load_design(None)
    loop = build_closed_loop(paper)
    res = simulate_c(paper, 0.1, 1e-4, output_step=1e-3, loop=loop, method="vern6", rtol=1e-9, atol=1e-11)
    assert res.method == "vern6" and res.w.shape == (101, loop.size)
    t, w = ca.SX.sym("t"), ca.SX.sym("w", loop.size)
    f = ca.Function("mascot_test_rhs", [t, w], [loop.rhs(t, w)])
    sol = solve_ivp(lambda tt, ww: np.asarray(f(tt, ww)).ravel(), (0, 0.1), loop.w0, method="DOP853", rtol=1e-12,
                    atol=1e-14, t_eval=res.t)
    assert sol.success
    assert np.abs(res.w - sol.y.T).max() <= 1e-8 * np.abs(sol.y).max()
