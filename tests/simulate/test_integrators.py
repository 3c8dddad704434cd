"""Tests of mascot.simulate.integrators: the RK4 step and the decimated chunk.

References, independent of the code under test: scipy's solve_ivp (DOP853, rtol 1e-12),
the matrix exponential of scipy.linalg.expm for a linear system, the classical RK4
formula typed into a plain Python loop (Hairer, Nørsett, Wanner, Solving ODEs I,
Table 1.2), and RK4's global error order 4 (ibid., Thm. II.3.6).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from mascot.simulate.integrators import rk4_chunk, rk4_step


def _pendulum() -> ca.Function:
    """ẋ = v, v̇ = −sin x − 0.2 v + 0.5 cos(2t): nonlinear and time-varying."""
    t, w = ca.SX.sym("t"), ca.SX.sym("w", 2)
    return ca.Function("pendulum", [t, w], [ca.vertcat(w[1], -ca.sin(w[0]) - 0.2 * w[1] + 0.5 * ca.cos(2 * t))])


def _pendulum_np(t, w):
    return np.array([w[1], -np.sin(w[0]) - 0.2 * w[1] + 0.5 * np.cos(2 * t)])


def _python_rk4(f, t, w, h, steps):
    """The classical RK4 formula in a plain loop (the reference)."""
    out = []
    for _ in range(steps):
        k1 = f(t, w)
        k2 = f(t + h / 2, w + h / 2 * k1)
        k3 = f(t + h / 2, w + h / 2 * k2)
        k4 = f(t + h, w + h * k3)
        w = w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = t + h
        out.append(w)
    return np.array(out)


def test_rk4_matches_solve_ivp_on_a_nonlinear_system() -> None:
    # Reference: scipy solve_ivp, DOP853 at rtol 1e-12 (the brief asks rtol 1e-10 at least).
    w0 = np.array([1.0, -0.5])
    ref = solve_ivp(_pendulum_np, (0.0, 1.0), w0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    f = rk4_chunk(_pendulum(), 1e-3, 1000, 1000)
    t, W = f(0.0, w0)
    assert float(t) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(np.asarray(W)[:, -1], ref, rtol=1e-10, atol=1e-11)


def test_rk4_is_fourth_order_on_a_linear_system() -> None:
    # Reference: w(T) = expm(A T) w0; RK4's global error is O(h^4): halving h divides it by ~16.
    A = np.array([[0.0, 1.0], [-4.0, -0.5]])
    t, w = ca.SX.sym("t"), ca.SX.sym("w", 2)
    rhs = ca.Function("lin", [t, w], [ca.mtimes(ca.DM(A), w)])
    w0 = np.array([1.0, 0.0])
    exact = expm(A * 1.0) @ w0
    errors = []
    for steps in (10, 20, 40, 80):
        W = np.asarray(rk4_chunk(rhs, 1.0 / steps, steps, steps)(0.0, w0)[1])[:, -1]
        errors.append(np.linalg.norm(W - exact))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 14.0) & (ratios < 18.5)), ratios
    assert np.log2(ratios[-1]) == pytest.approx(4.0, abs=0.15)


@pytest.mark.parametrize("steps, every", [(100, 10), (60, 1), (60, 60), (1000, 100)])
def test_chunk_grid_and_values_equal_a_per_step_python_loop(steps: int, every: int) -> None:
    # Reference: the plain Python RK4 loop above, sampled every `every` steps.
    w0 = np.array([0.3, 0.1])
    h, t0 = 2e-3, 0.7
    f = rk4_chunk(_pendulum(), h, steps, every)
    assert f.name() == "mascot_rk4_chunk"  # not ..._acc10_acc10 (TECH-NOTES)
    t, W = (np.asarray(o) for o in f(t0, w0))
    assert t.shape == (1, steps // every) and W.shape == (2, steps // every)
    np.testing.assert_allclose(t[0], t0 + h * every * np.arange(1, steps // every + 1), rtol=0, atol=1e-12)
    ref = _python_rk4(_pendulum_np, t0, w0, h, steps)[every - 1::every]
    np.testing.assert_allclose(W.T, ref, rtol=0, atol=1e-13)


def test_step_falls_back_to_mx_for_mx_only_rhs() -> None:
    # An MX rhs with a LAPACK QR solve has no SX evaluation: the step must be MX, and
    # equal to the same rhs written out by hand (w' = -M(w)^-1 w, M = [[2 + w0^2, 1], [1, 3]]).
    t, w = ca.MX.sym("t"), ca.MX.sym("w", 2)
    M = ca.vertcat(ca.horzcat(2 + w[0] ** 2, 1), ca.horzcat(1, 3))
    rhs = ca.Function("qr_rhs", [t, w], [-ca.solve(M, w, "lapackqr")])
    step = rk4_step(rhs, 0.01)
    assert step.is_a("MXFunction") and step.name() == "mascot_rk4_step"

    def f(_t, v):
        return -np.linalg.solve(np.array([[2 + v[0] ** 2, 1.0], [1.0, 3.0]]), v)

    t1, w1 = step(0.0, [1.0, -1.0])
    assert float(t1) == pytest.approx(0.01)
    np.testing.assert_allclose(np.asarray(w1).ravel(), _python_rk4(f, 0.0, np.array([1.0, -1.0]), 0.01, 1)[0],
                               atol=1e-15)


def test_sx_rhs_gives_an_sx_step() -> None:
    assert rk4_step(_pendulum(), 0.1).is_a("SXFunction")


@pytest.mark.parametrize("steps, every", [(10, 3), (0, 1), (10, 0)])
def test_chunk_rejects_bad_counts(steps: int, every: int) -> None:
    with pytest.raises(ValueError, match="multiple"):
        rk4_chunk(_pendulum(), 0.1, steps, every)


def test_step_rejects_bad_rhs_and_step() -> None:
    t, w = ca.SX.sym("t"), ca.SX.sym("w", 2)
    with pytest.raises(ValueError, match="same size"):
        rk4_step(ca.Function("bad", [t, w], [w[0]]), 0.1)
    with pytest.raises(ValueError, match="> 0"):
        rk4_step(_pendulum(), 0.0)
    with pytest.raises(TypeError):
        rk4_step(lambda t, w: w, 0.1)  # type: ignore[arg-type]
