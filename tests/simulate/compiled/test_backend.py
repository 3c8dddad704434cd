"""Tests of the compiled closed-loop simulator (mascot.simulate.compiled.backend, .build, .validate).

Reference: the CasADi RK4 backend (mascot.simulate.simulation.simulate) on the same step and
grid. Builds go to one cache folder per test session (MASCOT_CACHE), so each design
and option set is compiled once.
"""

from __future__ import annotations

import signal
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mascot.codegen import naming
from mascot.simulate.compiled.build_cache import build_hash, cache_root, cached_build

from mascot.simulate.compiled.raw_trajectory import read_raw
from mascot.simulate.compiled.backend import simulate_c
from mascot.simulate.compiled.project import project_hash
from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
from mascot.deploy.validation import SIMULATION_TOL, deviation, validate_simulation
from mascot.design.loader import load_design
from mascot.simulate.simulation import simulate
from mascot.symbolic.closed_loop import build_closed_loop

from _paths import DESIGNS

pytestmark = pytest.mark.build




@pytest.fixture(scope="module")
def paper():
    return load_design(None)


def _raw(path: Path, rows: np.ndarray, status: int, samples: int | None = None, nu: int = 0) -> None:
    nw = rows.shape[1] - 1 - nu
    head = struct.pack("<8sIIQddQiId", naming.RAW_MAGIC, 2 if nu else 1, nw,
                       rows.shape[0] if samples is None else samples, 1e-3, 1e-2, 10 * rows.shape[0], status,
                       nw + 1 + nu, 1e6)
    path.write_bytes(head + rows.astype("<f8").tobytes())


def test_raw_layout_reads_complete_records_only(tmp_path) -> None:
    rows = np.arange(12.0).reshape(3, 4)
    _raw(tmp_path / "a.bin", rows, 0)
    r = read_raw(tmp_path / "a.bin")
    assert r.w.shape == (3, 3) and np.array_equal(r.t, [0.0, 4.0, 8.0]) and r.status == 0 and r.steps == 30
    # killed mid-write: header still says "running" (-1), a partial last record is dropped
    (tmp_path / "b.bin").write_bytes((tmp_path / "a.bin").read_bytes()[:-8])
    data = bytearray((tmp_path / "b.bin").read_bytes())
    data[48:52] = struct.pack("<i", -1)  # status
    (tmp_path / "b.bin").write_bytes(bytes(data))
    assert read_raw(tmp_path / "b.bin").w.shape == (2, 3)
    _raw(tmp_path / "v2.bin", rows, 0, nu=1)  # version 2: t, w (2 values), u (1 value) per record
    r2 = read_raw(tmp_path / "v2.bin")
    assert r2.w.shape == (3, 2) and np.array_equal(r2.u[:, 0], [3.0, 7.0, 11.0])
    assert r.u is None  # version 1 has no controls
    (tmp_path / "c.bin").write_bytes(b"NOTMASCOT" * 10)
    with pytest.raises(Exception, match="not a mascot raw trajectory"):
        read_raw(tmp_path / "c.bin")


def test_paper_matches_casadi_backend(paper) -> None:
    loop = build_closed_loop(paper)
    ref = simulate(loop, 0.3, 1e-4, output_step=1e-3)
    res = simulate_c(paper, 0.3, 1e-4, output_step=1e-3, loop=loop)
    assert res.w.shape == ref.w.shape and res.steps == ref.steps == 3000 and res.method == "rk4"
    assert np.array_equal(res.w[0], loop.w0)  # the C initial state (init Functions in C) is the CasADi w0
    assert deviation(res.w, ref.w) <= SIMULATION_TOL
    for name in ("y", "yd", "z1", "u"):
        a, b = getattr(res, name), getattr(ref, name)
        assert a.shape == b.shape and np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())


@pytest.mark.slow
def test_chain3_short_horizon_and_divergence() -> None:
    d = load_design(DESIGNS / "chain3_expressions.toml")
    v = validate_simulation(d, horizon=0.02)
    assert v["passed"] and not v["diverged"] and v["samples"] == 21, v
    loop = build_closed_loop(d)
    ref = simulate(loop, 0.1, 1e-4)  # the loop leaves state_limit = 1e6 after ~0.03 s
    res = simulate_c(d, 0.1, 1e-4, loop=loop)
    assert ref.diverged and res.diverged and res.diverged_at == ref.diverged_at
    assert res.diverged_agent == ref.diverged_agent and res.message == ref.message
    assert res.w.shape == ref.w.shape and deviation(res.w, ref.w) <= SIMULATION_TOL


def test_cache_is_reused_and_keyed_by_options(paper, build_cache_root) -> None:
    first = cached_build(paper)
    stamp = (first / ".complete").stat().st_mtime_ns
    assert cached_build(paper) == first and (first / ".complete").stat().st_mtime_ns == stamp  # not rebuilt
    assert first.parent == cache_root() == build_cache_root
    keys = {project_hash(paper, v, o, n, r) for v in (None, "tracking") for o in (True, False)
            for n in (True, False) for r in ("double", "float")}
    assert len(keys) == 16
    assert build_hash("x", "-O2") != build_hash("x", "-O3")


@pytest.mark.subprocess
def test_signal_stops_the_simulator_cleanly(paper, tmp_path) -> None:
    exe = cached_build(paper) / "mascot_sim"
    out = tmp_path / "t.bin"
    p = subprocess.Popen([str(exe), str(out), "1e-4", "10", "10000000", "1e6", "100"], stdout=subprocess.PIPE,
                         text=True)
    assert p.stdout.readline().startswith("t ")  # running
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=30) == 130
    r = read_raw(out)
    assert r.status == 2 and r.w.shape[0] >= 101 and r.steps == 10 * (r.w.shape[0] - 1)


@pytest.mark.subprocess
def test_usage_errors(paper, tmp_path) -> None:
    exe = cached_build(paper) / "mascot_sim"
    assert subprocess.run([str(exe)], capture_output=True).returncode == 2
    assert subprocess.run([str(exe), str(tmp_path / "x"), "-1", "10", "5"], capture_output=True).returncode == 2


def test_rk45_follows_scipy_error_control(paper, tmp_path) -> None:
    """The C Dormand-Prince uses scipy RK45's tableau, error norm, step control and dense output."""
    import casadi as ca
    from scipy.integrate import solve_ivp

    from mascot.simulate.compiled.simulator_process import run_simulator

    loop = build_closed_loop(paper)
    T, dt, rtol, atol = 0.2, 1e-3, 1e-6, 1e-8
    inputs = write_inputs(tmp_path / "inputs.bin", runtime_inputs(paper))
    raw, _ = run_simulator(cached_build(paper) / "mascot_sim", tmp_path / "d.bin", dt, 1, round(T / dt), rtol=rtol,
                           atol=atol, inputs=inputs)
    t, w = ca.SX.sym("t"), ca.SX.sym("w", loop.size)
    f = ca.Function("mascot_test_rhs", [t, w], [loop.rhs(t, w)])
    sol = solve_ivp(lambda tt, ww: np.asarray(f(tt, ww)).ravel(), (0, T), loop.w0, method="RK45", rtol=rtol,
                    atol=atol, t_eval=raw.t)
    assert raw.status == 0 and raw.w.shape == (201, loop.size)
    assert abs(raw.evals - sol.nfev) <= 0.02 * sol.nfev  # same steps up to rounding-level decisions
    assert np.abs(raw.w - sol.y.T).max() <= 1e-6 * np.abs(sol.y).max()
    res = simulate_c(paper, T, 1e-4, loop=loop, method="rk45")
    ref = simulate(loop, T, 1e-4)
    assert res.method == "rk45" and res.w.shape == ref.w.shape
    assert np.abs(res.w - ref.w).max() <= 1e-6 * np.abs(ref.w).max()


def test_controls_written_by_the_simulator_equal_the_closed_loop_signals(paper) -> None:
    """u at the samples comes from the generated controllers in mascot_sim; the reference is the CasADi
    ``signals`` Function of the closed loop evaluated on the same samples (an independent evaluation)."""
    from mascot.simulate.simulation import _signals

    loop = build_closed_loop(paper)
    res = simulate_c(paper, 0.3, 1e-4, output_step=1e-2, loop=loop)
    _, _, _, u_ref = _signals(loop, res.t, res.w)
    assert res.u.shape == u_ref.shape == (31, 4, 3)
    np.testing.assert_allclose(res.u, u_ref, rtol=1e-12, atol=1e-9 * np.abs(u_ref).max())
    res45 = simulate_c(paper, 0.3, 1e-4, output_step=1e-2, loop=loop, method="rk45")  # dense-output samples too
    np.testing.assert_allclose(res45.u, _signals(loop, res45.t, res45.w)[3], rtol=1e-12,
                               atol=1e-9 * np.abs(u_ref).max())
