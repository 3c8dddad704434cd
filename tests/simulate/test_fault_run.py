"""Tests of simulating through faults (mascot.simulate.fault_run, PhaseFaults in the closed loop).

References are independent of the code under test: the consensus error (16) recomputed
from the sampled trajectories with the faulted weights, the closed-form statistics of a
random-phase cosine sum, and the plant (1) difference a disturbance step must make.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from mascot.simulate.fault_run import phase_cuts, phase_metrics, simulate_with_faults
from mascot.design.loader import loads_design
from mascot.symbolic.closed_loop import PhaseFaults, build_closed_loop, noise_signal
from _paths import DESIGNS

BASE = (DESIGNS / "feasible_scalar.toml").read_text()  # path 1 - 2 - 3, agent 1 pinned, m = 1, n = 2


def with_faults(text: str) -> str:
    return BASE + "\n" + text


def run(design, t_final=1.0):
    return simulate_with_faults(design, None, observer=True, network=True, t_final=t_final, step=1e-3,
                                output_step=1e-3)


def test_link_loss_isolates_an_agent():
    d = loads_design(with_faults('[[faults]]\nkind = "link-loss"\nagents = [2, 3]\nstart = 0.3\nend = 0.6\n'))
    assert phase_cuts(d, 1.0, 1e-3) == [0.0, 0.3, 0.6, 1.0]
    _, res, phases = run(d)
    assert not res.diverged and np.all(np.diff(res.t) > 0) and res.t[-1] == pytest.approx(1.0)
    during = (res.t > 0.3 + 1e-9) & (res.t < 0.6 - 1e-9)
    # agent 3 has no neighbour and no leader link in [0.3, 0.6): z_3 = 0 by (16)
    assert np.all(res.z1[during, 2, 0] == 0.0)
    # agent 2 then only sees agent 1: z_2 = a_21 (x_2 - x_1), from the samples
    np.testing.assert_allclose(res.z1[during, 1, 0], res.y[during, 1, 0] - res.y[during, 0, 0], atol=1e-14)
    after = res.t > 0.6 + 1e-9
    np.testing.assert_allclose(res.z1[after, 1, 0], 2 * res.y[after, 1, 0] - res.y[after, 0, 0] - res.y[after, 2, 0],
                               atol=1e-14)
    assert [(p["start"], p["end"]) for p in phase_metrics(res, phases)] == [(0.0, 0.3), (0.3, 0.6), (0.6, 1.0)]


def test_saturation_bounds_the_applied_input():
    d = loads_design(with_faults('[[faults]]\nkind = "saturation"\nlimit = 0.05\nstart = 0.0\n'))
    _, res, _ = run(d)
    assert np.abs(res.u).max() <= 0.05 + 1e-15
    assert np.isclose(np.abs(res.u).max(), 0.05)  # the limit is reached (unsaturated peak is larger)


def test_dropout_freeze_neighbours_see_the_held_output():
    d = loads_design(with_faults('[[faults]]\nkind = "dropout"\nagents = [3]\nmode = "freeze"\nstart = 0.2\nend = 0.7\n'))
    _, res, _ = run(d)
    k0 = int(np.argmin(np.abs(res.t - 0.2)))
    held = res.y[k0, 2, 0]
    during = (res.t > 0.2 + 1e-9) & (res.t < 0.7 - 1e-9)
    assert np.ptp(res.y[during, 2, 0]) > 0  # agent 3 itself keeps moving
    # agent 2's controller sees the held x_3^1(0.2): its input equals that of a loop built with it frozen
    loop = build_closed_loop(d, None, faults=PhaseFaults(frozen={3: np.array([held])}))
    k = np.flatnonzero(during)[10]
    u_frozen = np.array(loop.signals(res.t[k], res.w[k])[3]).ravel()
    np.testing.assert_allclose(u_frozen, res.u[k].ravel(), rtol=1e-12, atol=1e-14)
    nominal = build_closed_loop(d, None)  # with the live x_3, agent 2's input would differ
    assert not np.isclose(np.array(nominal.signals(res.t[k], res.w[k])[3]).ravel()[1], res.u[k, 1, 0])


def test_noise_has_the_stated_statistics():
    t = ca.MX.sym("t")
    f = ca.Function("n", [t], [noise_signal(t, 0.3, (7, 1), 2)])
    ts = np.linspace(0.0, 20.0, 40001)
    v = np.array(f.map(ts.size)(ts[None, :]))
    # a sum of K cosines with independent uniform phases, scaled by sqrt(2/K): mean 0, variance std²
    assert abs(v.mean()) < 0.02 and np.std(v[0]) == pytest.approx(0.3, rel=0.1) and np.std(v[1]) == pytest.approx(0.3, rel=0.1)
    assert not np.allclose(v[0], v[1])  # every component has its own stream
    g = ca.Function("m", [t], [noise_signal(t, 0.3, (7, 1), 2)])
    np.testing.assert_array_equal(np.array(g.map(50)(ts[None, :50])), v[:, :50])  # reproducible from the seed


def test_disturbance_step_adds_to_the_plant():
    d = loads_design(BASE)
    nominal = build_closed_loop(d, None)
    stepped = build_closed_loop(d, None, faults=PhaseFaults(disturbance_step={(2, 2): np.array([0.7])}))
    w = np.random.default_rng(1).standard_normal(nominal.size) * 0.1
    diff = np.array(stepped.rhs(0.4, w) - nominal.rhs(0.4, w)).ravel()
    expected = np.zeros(nominal.size)
    expected[nominal.layout[1].x.start + 1] = 0.7  # x_2^2 of agent 2: ẋ² gains d² + 0.7 (1)
    np.testing.assert_allclose(diff, expected, atol=1e-14)


@pytest.mark.subprocess
@pytest.mark.slow
def test_cli_simulate_reports_phases(tmp_path):
    import subprocess
    import sys

    f = tmp_path / "faults.toml"
    f.write_text(with_faults('[[faults]]\nkind = "leader-loss"\nagents = [1]\nstart = 0.2\nend = 0.4\n'))
    p = subprocess.run([sys.executable, "-m", "mascot", "simulate", str(f), "--t-final", "0.5", "--json",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert [(ph["start"], ph["end"]) for ph in doc["phases"]] == [(0.0, 0.2), (0.2, 0.4), (0.4, 0.5)]
    assert doc["faults"][0]["kind"] == "leader-loss" and doc["lyapunov"] is None and "lyapunov_note" in doc
    q = subprocess.run([sys.executable, "-m", "mascot", "simulate", str(f), "--backend", "c", "--out",
                        str(tmp_path / "c")], capture_output=True, text=True, timeout=300)
    assert q.returncode == 2 and "--backend" in q.stderr


def test_rate_limit_bounds_the_slew_of_the_applied_input():
    d = loads_design(with_faults('[[faults]]\nkind = "rate-limit"\nrate = 2.0\nstart = 0.2\nend = 0.8\n'))
    loop, res, _ = run(d)
    assert loop.layout[0].actuator is not None and not res.diverged
    during = (res.t > 0.2 + 1e-9) & (res.t < 0.8 - 1e-9)
    slew = np.abs(np.diff(res.u[during], axis=0)) / np.diff(res.t[during])[:, None, None]
    assert slew.max() <= 2.0 * (1 + 1e-6)  # |du/dt| <= rate between samples while the limit acts
    free = build_closed_loop(d, None)  # without the fault the input moves faster than the limit
    res_free = run(loads_design(BASE))[1]
    k = (res_free.t > 0.2) & (res_free.t < 0.8)
    assert (np.abs(np.diff(res_free.u[k], axis=0)) / 1e-3).max() > 2.0
    assert free.size + 0 < loop.size  # the actuator states (s = 1 per agent) are part of w
