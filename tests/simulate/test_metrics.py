"""Tests of mascot.simulate.metrics on synthetic trajectories whose metrics are computed by hand.

Reference: the definitions in the module docstring (final window = last 25 % of the
horizon, largest |component| per agent, percent of A = max |y^d|), applied by hand to
piecewise-constant errors; claims compared as bounds (verify.claims, kind "bound").
"""

from __future__ import annotations

import numpy as np
import pytest

from mascot.simulate.metrics import claims_audit, compute_metrics
from mascot.simulate.simulation import SimulationResult


def _result(err_before: float = 0.3, err_window: tuple[float, float] = (0.01, -0.004),
            z_window: tuple[float, float] = (0.02, 0.001), amplitude: float = 2.0) -> SimulationResult:
    """t = 0..8 s (81 samples), N = 2, m = 2, s = 1; errors constant before / inside t >= 6."""
    t = np.linspace(0.0, 8.0, 81)
    yd = np.stack([amplitude * np.sin(t), 0.5 * np.cos(t)], axis=1)
    yd[20, 0] = amplitude  # the amplitude is reached exactly once (t = 2)
    inside = (t >= 6.0)[:, None]
    e = np.zeros((81, 2, 2))
    z = np.zeros((81, 2, 2))
    for i in range(2):
        e[:, i, i] = np.where(inside[:, 0], err_window[i], err_before)
        z[:, i, 1 - i] = np.where(inside[:, 0], z_window[i], -5.0)
    u = np.zeros((81, 2, 1))
    u[3, 0, 0], u[70, 1, 0] = -7.0, 4.0
    return SimulationResult(t=t, w=np.zeros((81, 1)), y=yd[:, None, :] + e, yd=yd, z1=z, u=u, diverged=False,
                            diverged_at=None, diverged_agent=None, method="rk4", step=1e-3, steps=8000,
                            wall_time=0.0)


def test_final_window_metrics_by_hand() -> None:
    m = compute_metrics(_result())
    assert m.window == (6.0, 8.0)  # last 25 % of [0, 8]; the sample at t = 6 belongs to it
    assert m.amplitude == pytest.approx(2.0)
    np.testing.assert_allclose(m.tracking_error_final, [0.01, 0.004], rtol=1e-12)
    np.testing.assert_allclose(m.consensus_error_final, [0.02, 0.001], rtol=1e-12)
    np.testing.assert_allclose(m.peak_input, [7.0, 4.0])  # whole run, not the window
    np.testing.assert_allclose(m.tracking_error_final_percent, [0.5, 0.2], rtol=1e-12)
    np.testing.assert_allclose(m.consensus_error_final_percent, [1.0, 0.05], rtol=1e-12)
    assert m.tracking_error_percent == pytest.approx(0.5) and m.consensus_error_percent == pytest.approx(1.0)
    js = m.to_json()
    assert js["tracking_error_final"] == pytest.approx([0.01, 0.004]) and js["window"] == [6.0, 8.0]


def test_window_fraction_changes_the_window() -> None:
    m = compute_metrics(_result(), window=1.0)
    np.testing.assert_allclose(m.tracking_error_final, [0.3, 0.3])
    with pytest.raises(ValueError):
        compute_metrics(_result(), window=0.0)


def test_zero_amplitude_gives_nan_percent_and_a_failed_claim() -> None:
    m = compute_metrics(_zero_leader())
    assert np.isnan(m.tracking_error_percent)
    (c,) = claims_audit(m, None, {"tracking_error_percent": 0.5})
    assert not c.agrees
    assert m.to_json()["tracking_error_percent"] is None


def _zero_leader() -> SimulationResult:
    r = _result()
    zeros = np.zeros_like(r.yd)
    return SimulationResult(**{**r.__dict__, "yd": zeros, "y": r.y - r.yd[:, None, :]})


CLAIMS = {"tracking_error_percent": 0.5, "consensus_error_percent": 1.0, "network_only_error_percent": 2.0,
          "lambda_max_delta": 4.4142}


def test_claims_audit_passes_below_the_bound_and_fails_above() -> None:
    with_obs = compute_metrics(_result(err_window=(0.0099, 0.0), z_window=(0.0199, 0.0)))  # 0.495 %, 0.995 %
    without = compute_metrics(_result(err_window=(0.05, 0.0)))  # 2.5 % > 2 %
    claims = claims_audit(with_obs, without, CLAIMS)
    assert [c.name for c in claims] == ["tracking_error_percent", "consensus_error_percent",
                                        "network_only_error_percent"]  # lambda_max_delta skipped
    got = {c.name: (c.computed, c.agrees) for c in claims}
    assert got["tracking_error_percent"] == (pytest.approx(0.495), True)
    assert got["consensus_error_percent"] == (pytest.approx(0.995), True)
    assert got["network_only_error_percent"] == (pytest.approx(2.5), False)
    worse = compute_metrics(_result(err_window=(0.0102, 0.0), z_window=(0.03, 0.0)))
    assert not any(c.agrees for c in claims_audit(worse, None, CLAIMS))


def test_claims_audit_skips_missing_runs_and_claims() -> None:
    m = compute_metrics(_result())
    assert [c.name for c in claims_audit(None, m, CLAIMS)] == ["network_only_error_percent"]
    assert claims_audit(m, m, {"lambda_max_delta": 4.4142}) == []
    (c,) = claims_audit(m, m, {"network_only_error_percent": 0.6})
    assert c.computed == pytest.approx(0.5) and c.agrees  # the tracking error of the run without observer


def test_diverged_runs_fail_and_interrupted_runs_decide_nothing() -> None:
    from dataclasses import replace

    good = _result(err_window=(0.0, 0.0), z_window=(0.0, 0.0))
    diverged = compute_metrics(replace(good, diverged=True, diverged_at=7.0))
    claims = claims_audit(diverged, diverged, CLAIMS)
    assert len(claims) == 3 and not any(c.agrees for c in claims)
    assert all(c.computed == float("inf") for c in claims)  # small errors before the blow-up do not count
    assert claims_audit(compute_metrics(replace(good, interrupted=True)), None, CLAIMS) == []
