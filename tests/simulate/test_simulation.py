"""Tests of mascot.simulate.simulation (simulate) and mascot.simulate.trajectory (the npz layout).

References, independent of the code under test: a plain per-step Python RK4 loop
(classical formula, Hairer-Nørsett-Wanner Table 1.2), the closed-form error of the
hand-made PD loop, e(t) = expm(M t) e(0) with M = [[0, 1], [-k_p, -k_d]]
(tests/support/_handmade.py), and the exact blow-up time t = 1 of ẇ = w², w(0) = 1.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from scipy.linalg import expm

from _handmade import blowup_loop, tracking_loop
from mascot.kernel.errors import DesignError, UsageError
from mascot.simulate.simulation import DEFAULT_OUTPUT_STEP, load_npz, save_npz, simulate


def _python_rk4(loop, h: float, steps: int) -> np.ndarray:
    """Every state of a per-step Python RK4 loop on loop.rhs (the reference)."""
    def f(t, w):
        return np.asarray(loop.rhs(t, w)).ravel()

    w, out = np.array(loop.w0, float), [np.array(loop.w0, float)]
    for k in range(steps):
        t = k * h
        k1 = f(t, w)
        k2 = f(t + h / 2, w + h / 2 * k1)
        k3 = f(t + h / 2, w + h / 2 * k2)
        k4 = f(t + h, w + h * k3)
        w = w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(w)
    return np.array(out)


def test_chunked_grid_and_values_equal_a_python_loop() -> None:
    loop = tracking_loop(N=2, m=2)
    # 50 samples of 10 steps; chunks of 7 samples leave a remainder chunk of 1.
    res = simulate(loop, 0.5, 1e-3, output_step=1e-2, chunk_steps=70)
    np.testing.assert_allclose(res.t, np.arange(51) * 1e-2, rtol=0, atol=1e-15)
    ref = _python_rk4(loop, 1e-3, 500)[::10]
    np.testing.assert_allclose(res.w, ref, rtol=0, atol=1e-12)
    assert res.steps == 500 and not res.diverged and res.diverged_at is None and not res.interrupted
    assert res.y.shape == (51, 2, 2) and res.yd.shape == (51, 2) and res.z1.shape == (51, 2, 2)
    assert res.u.shape == (51, 2, 2) and res.method == "rk4" and res.step == 1e-3


def test_tracking_error_matches_the_closed_form() -> None:
    kp, kd = 4.0, 3.0
    loop = tracking_loop(N=3, m=2, kp=kp, kd=kd)
    res = simulate(loop, 2.0, 1e-3, output_step=0.1)
    M = np.array([[0.0, 1.0], [-kp, -kd]])
    for i in range(3):
        for j in range(2):
            # e(0) = p_i(0) - y^d_j(0), ė(0) = v_i(0) - ẏ^d_j(0) with y^d_j = sin(t + j π/2)
            e0 = np.array([0.5 * (i + 1) - np.sin(j * np.pi / 2), -np.cos(j * np.pi / 2)])
            e = np.array([(expm(M * t) @ e0)[0] for t in res.t])
            np.testing.assert_allclose(res.y[:, i, j] - res.yd[:, j], e, atol=1e-9)
    # z_i^1 of the path graph pinned at agent 1 (tests/support/_handmade.py), typed in from y
    y, yd = res.y, res.yd
    np.testing.assert_allclose(res.z1[:, 0], (y[:, 0] - y[:, 1]) + (y[:, 0] - yd), atol=1e-12)
    np.testing.assert_allclose(res.z1[:, 1], (y[:, 1] - y[:, 0]) + (y[:, 1] - y[:, 2]), atol=1e-12)


@pytest.mark.parametrize("method", ["cvodes", "bdf"])
def test_adaptive_methods_agree_with_rk4(method: str) -> None:
    loop = tracking_loop(N=2, m=2)
    ref = simulate(loop, 1.0, 1e-3, output_step=0.05)
    res = simulate(loop, 1.0, 1e-3, method=method, output_step=0.05, chunk_steps=200)
    np.testing.assert_allclose(res.t, ref.t, atol=1e-15)
    np.testing.assert_allclose(res.w, ref.w, atol=1e-6)
    assert res.method == method and res.steps > 0 and res.step == 0.05 and not res.diverged


@pytest.mark.parametrize("method", ["rk4", "cvodes", "bdf"])
def test_blow_up_stops_cleanly(method: str) -> None:
    # ẇ = w², w(0) = 1: w = 1/(1 - t) blows up at t = 1. RK4 lags the exact solution by
    # about one step, so the first sample beyond the limit is t = 1 + h; cvodes/bdf stop at 1.
    chunk_steps, h = 100, 1e-3
    res = simulate(blowup_loop(), 2.0, h, method=method, chunk_steps=chunk_steps)
    chunk = chunk_steps * h
    assert res.diverged and not res.interrupted
    assert abs(res.diverged_at - 1.0) <= chunk
    assert res.t[-1] < res.diverged_at and res.t[-1] <= 1.0
    assert np.all(np.isfinite(res.w)) and np.all(np.abs(res.w) <= 1e6)
    assert res.t.size == res.w.shape[0] == res.y.shape[0] and res.t.size > 900
    assert res.diverged_agent == 1 and res.message
    # everything kept is the real solution up to the last good sample (early samples exactly)
    np.testing.assert_allclose(res.w[:500, 0], 1.0 / (1.0 - res.t[:500]), rtol=1e-6)


def test_state_limit_is_honoured() -> None:
    res = simulate(blowup_loop(), 2.0, 1e-3, state_limit=10.0)
    assert res.diverged and res.diverged_at == pytest.approx(0.9, abs=2e-3)  # 1/(1 - t) = 10 at t = 0.9
    assert np.all(res.w <= 10.0)


def test_keyboard_interrupt_keeps_the_partial_result() -> None:
    calls = []

    def progress(t: float) -> None:
        calls.append(t)
        if len(calls) == 2:
            raise KeyboardInterrupt

    res = simulate(tracking_loop(N=2, m=2), 1.0, 1e-3, chunk_steps=100, progress=progress)
    assert res.interrupted and not res.diverged
    np.testing.assert_allclose(calls, [0.1, 0.2])
    assert res.t[-1] == pytest.approx(0.2) and res.w.shape[0] == 201


def test_progress_reports_every_chunk() -> None:
    calls = []
    simulate(tracking_loop(N=1, m=1), 0.25, 1e-3, chunk_steps=100, progress=calls.append)
    np.testing.assert_allclose(calls, [0.1, 0.2, 0.25])


def test_default_output_step_and_validation() -> None:
    loop = tracking_loop(N=1, m=1)
    res = simulate(loop, 0.01, 1e-4)
    assert DEFAULT_OUTPUT_STEP == 1e-3 and res.output_step == 1e-3 and res.t.size == 11
    with pytest.raises(UsageError, match="output_step.*not a multiple"):
        simulate(loop, 0.01, 3e-4)
    with pytest.raises(UsageError, match="step.*longer"):
        simulate(loop, 0.01, 0.1)
    with pytest.raises(UsageError, match="t_final"):
        simulate(loop, -1.0, 1e-3)
    with pytest.raises(UsageError, match="step"):
        simulate(loop, 1.0, float("nan"))
    with pytest.raises(UsageError, match="method"):
        simulate(loop, 1.0, 1e-3, method="euler")


def test_npz_roundtrip_layout_and_determinism(tmp_path) -> None:
    res = simulate(tracking_loop(N=2, m=2), 0.1, 1e-3)
    meta = {"design": "hand-made", "variant": "pd", "nan_becomes_null": float("nan")}
    p1, p2 = save_npz(res, tmp_path / "a.npz", meta), save_npz(res, tmp_path / "b.npz", meta)
    assert p1.read_bytes() == p2.read_bytes()
    with zipfile.ZipFile(p1) as zf:
        assert zf.namelist() == ["t.npy", "w.npy", "y.npy", "yd.npy", "z1.npy", "u.npy", "meta.npy"]
    with np.load(p1, allow_pickle=False) as z:  # readable without pickle, by plain numpy
        assert z["w"].dtype == np.float64 and z["meta"].dtype == np.uint8
    back, doc = load_npz(p1)
    for name in ("t", "w", "y", "yd", "z1", "u"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert doc["format"] == "mascot-trajectory" and doc["version"] == 1 and doc["design"] == "hand-made"
    assert doc["nan_becomes_null"] is None and doc["result"]["steps"] == res.steps
    assert back.method == "rk4" and back.steps == res.steps and back.diverged is False
    with pytest.raises(ValueError, match="reserved"):
        save_npz(res, tmp_path / "c.npz", {"result": 1})


def test_load_npz_rejects_bad_files(tmp_path) -> None:
    bad = tmp_path / "bad.npz"
    np.savez(bad, t=np.zeros(3))
    with pytest.raises(DesignError, match="missing entries"):
        load_npz(bad)
    with pytest.raises(DesignError, match="cannot read"):
        load_npz(tmp_path / "absent.npz")


def test_paper_example_short_run() -> None:
    from mascot.design.loader import load_design
    from mascot.symbolic.closed_loop import build_closed_loop

    try:
        loop = build_closed_loop(load_design(None))
    except NotImplementedError:
        pytest.skip("build_closed_loop is not written yet")
    res = simulate(loop, 0.02, 1e-4)
    ref = simulate(loop, 0.02, 5e-5, output_step=1e-3)
    assert not res.diverged and res.y.shape == (21, 4, 3) and res.u.shape == (21, 4, 3)
    # Halving the step changes the plant states x_i little (RK4 self-convergence; measured
    # 2e-6 over 0.05 s). The weights Ŵ are not compared: at t = 0 the observer states move
    # at |η̇| ≈ 3e7 and Ŵ after the first steps scales with h (an under-resolved start).
    xs = np.r_[tuple(np.arange(a.x.start, a.x.stop) for a in loop.layout)]
    np.testing.assert_allclose(res.w[:, xs], ref.w[:, xs], rtol=0, atol=1e-5)
    np.testing.assert_allclose(res.y[0], np.array([[0, 0, 0], [5, 5, 5], [10, 10, 10], [15, 15, 15]], float))
