"""Mapped CasADi Functions in compiled C (simulate/compiled/function_cache.py), issue 32.

Reference: CasADi's own virtual machine evaluating the same Function (``Function.map``), an
independent evaluator of the same expression graph; the compiled values must agree to 1e-13
relative (measured: equal).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from mascot.design.loader import load_design
from mascot.simulate.compiled.function_cache import mapped
from mascot.symbolic.closed_loop import build_closed_loop
from mascot.symbolic.lyapunov import lyapunov_terms

pytestmark = pytest.mark.build


def _agree(a, b) -> None:
    for x, y in zip(a, b):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        assert x.shape == y.shape and np.all(np.abs(x - y) <= 1e-13 * (1 + np.abs(y)))


def test_a_compiled_map_equals_the_virtual_machine(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path))
    t, w = ca.SX.sym("t"), ca.SX.sym("w", 3)
    f = ca.Function("mascot_test_mapped", [t, w], [ca.sin(t) * w[0] + ca.exp(-w[1] ** 2) / (1 + w[2] ** 2),
                                                   ca.sqrt(ca.sumsqr(w))])
    K = 257
    rng = np.random.default_rng(3)
    T, W = rng.uniform(0, 20, (1, K)), rng.standard_normal((3, K))
    fast = mapped(f, K, work=0)
    assert list((tmp_path / "functions").glob("mascot_test_mapped-*.so"))
    _agree(fast(T, W), f.map(K)(T, W))
    again = mapped(f, K, work=0)  # from the cache: the same library
    _agree(again(T, W), f.map(K)(T, W))


def test_below_the_threshold_it_is_the_virtual_machine(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path))
    x = ca.SX.sym("x")
    f = ca.Function("mascot_test_small", [x], [2 * x])
    assert np.allclose(np.asarray(mapped(f, 4)(np.arange(4.0)[None, :])), 2 * np.arange(4.0))
    assert not (tmp_path / "functions").exists()


def test_the_audit_function_of_the_paper_example(tmp_path, monkeypatch) -> None:
    """The Lyapunov audit's kind of Function (V's terms and V̇, expanded to SX) on 64 random states near w(0)."""
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path))
    d = load_design(None)
    loop = build_closed_loop(d)
    lyap = lyapunov_terms(d, loop)
    t, w = ca.MX.sym("t"), ca.MX.sym("w", lyap.size)  # as the audit builds it: one expanded SX Function
    f = ca.Function("mascot_test_audit", [t, w], [*lyap.terms(t, w), lyap.Vdot(t, w)]).expand()
    K = 64
    rng = np.random.default_rng(0)
    T = rng.uniform(0, 20, (1, K))
    W = np.asarray(loop.w0, dtype=float)[:, None] + 1e-2 * rng.standard_normal((loop.size, K))
    _agree(mapped(f, K, work=0)(T, W), f.map(K)(T, W))


def test_a_huge_function_stays_in_the_virtual_machine(tmp_path, monkeypatch) -> None:
    from mascot.simulate.compiled.function_cache import MAX_INSTRUCTIONS

    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 50)
    e = x
    while ca.Function("probe", [x], [e]).n_instructions() <= MAX_INSTRUCTIONS:
        e = ca.sin(e) + x
    f = ca.Function("mascot_test_huge", [x], [ca.sum1(e)])
    mapped(f, 10, work=0)(np.zeros((50, 10)))
    assert not (tmp_path / "functions").exists()


def test_the_compiled_loop_takes_what_a_map_takes(tmp_path, monkeypatch) -> None:
    """An input every sample shares ((n, 1)), a structurally zero output, and a wrong shape refused."""
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path))
    t, w = ca.SX.sym("t"), ca.SX.sym("w", 2)
    f = ca.Function("mascot_test_shared", [t, w], [ca.vertcat(t * w[0], ca.cos(w[1])), ca.SX(2, 1)])
    assert not f.sparsity_out(1).is_dense()  # stored as no values: the compiled loop writes zeros
    K = 33
    T = np.linspace(0.0, 1.0, K)[None, :]
    W = np.array([[2.0], [0.5]])  # the same w for every sample
    fast = mapped(f, K, work=0)
    assert list((tmp_path / "functions").glob("mascot_test_shared-*.so"))
    _agree(fast(T, W), [np.asarray(ca.densify(v)) for v in f.map(K)(T, W)])
    with pytest.raises(ValueError, match=r"input 1 must have shape \(2, 33\) or \(2, 1\)"):
        fast(T, np.zeros((2, 5)))
