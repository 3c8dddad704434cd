"""``--method auto`` of the compiled simulator (simulate/compiled/templates/auto_switch.h), issue 32.

References, each independent of the code under test: the closed-form solution y = sin t of the
Prothero-Robinson problem (tests/support/_prothero.py) for any lam(t); the stability interval of
Dormand-Prince 5(4) on the negative real axis, about [-3.31, 0] (Hairer, Wanner, Solving ODE II, Sec. IV.2),
which forces rk45 to at least 10 |lam| / 3.31 steps over 10 s on lam = -1e4; the compiled fixed-step RK4 at
a fine step (validated against the CasADi backend in tests/simulate/compiled/test_backend.py).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from mascot.design.loader import load_design, loads_design
from mascot.simulate.compiled.backend import simulate_c
from mascot.simulate.compiled.simulator_process import run_simulator
from mascot.symbolic.closed_loop import build_closed_loop
from _paths import EXAMPLES
from _prothero import prothero_robinson_sim

pytestmark = pytest.mark.build

T = np.arange(101) * 0.1


def _run(exe, tmp, method, rtol):
    raw, _ = run_simulator(exe, tmp / "pr.bin", 0.1, 1, 100, rtol=rtol, atol=rtol, method=method)
    assert raw.status == 0 and raw.w.shape == (101, 1)
    return raw, float(np.abs(raw.w[:, 0] - np.sin(T)).max())


def test_a_stiff_problem_switches_to_rodas5p(tmp_path) -> None:
    """lam = -1e4: rk45 is held to its stability limit (measured 30,202 steps against the bound 30,211), auto
    switches once after Hairer's 15 stiff steps and then needs Rodas5P's few (measured 30 + 60 at rtol 1e-8),
    with Rodas5P's accuracy (3.2e-7 against 3.1e-7)."""
    exe = prothero_robinson_sim(tmp_path, -1.0e4)
    rk45, _ = _run(exe, tmp_path, "rk45", 1e-8)
    assert rk45.steps >= 0.95 * 10 * 1e4 / 3.31
    auto, err = _run(exe, tmp_path, "auto", 1e-8)
    _, err_ros = _run(exe, tmp_path, "rodas5p", 1e-8)
    assert auto.counts["switches"] == 1 and auto.counts["dp_steps"] >= 15 and auto.counts["ros_steps"] > 0
    assert auto.steps == auto.counts["dp_steps"] + auto.counts["ros_steps"] and auto.steps < rk45.steps / 100
    assert err <= 1e-6 and err <= 2 * err_ros


def test_a_problem_that_is_never_stiff_is_dormand_prince_bit_for_bit(tmp_path) -> None:
    """lam = -1: h |lam| stays far below 3.25, so auto never switches and is rk45 exactly."""
    exe = prothero_robinson_sim(tmp_path, -1.0)
    for rtol in (1e-5, 1e-8):
        rk45, _ = _run(exe, tmp_path, "rk45", rtol)
        auto, _ = _run(exe, tmp_path, "auto", rtol)
        assert auto.counts["switches"] == 0 and auto.counts["ros_steps"] == 0
        assert np.array_equal(auto.w, rk45.w) and auto.evals == rk45.evals


def test_stiffness_that_fades_switches_back(tmp_path) -> None:
    """lam(t) = -1e4 e^(-2t): stiff at the start, |lam| < 1 after 4.6 s; auto goes to Rodas5P and back to
    Dormand-Prince (the Gershgorin bound of J in the error weights, h rho <= 3.25 on 3 steps), and stays
    as accurate as either method alone (measured 1.1e-7 at rtol 1e-8; rk45 1.1e-7, rodas5p 1.3e-8)."""
    exe = prothero_robinson_sim(tmp_path, "-1e4 * exp(-2 * t)", "2e4 * exp(-2 * t)")
    auto, err = _run(exe, tmp_path, "auto", 1e-8)
    rk45, _ = _run(exe, tmp_path, "rk45", 1e-8)
    assert auto.counts["switches"] == 2
    assert err <= 1e-6 and auto.steps < rk45.steps / 2


@pytest.fixture(scope="module")
def stiff_paper():
    """The paper example with a 100x faster DSC filter (a pole at -1e4), as bench/bench_codegen.py --stiff."""
    text = (EXAMPLES / "jin2023_uav.toml").read_text()
    text = re.sub(r"(?m)^filter_time_constants = \[0\.01\]", "filter_time_constants = [0.0001]", text)
    return loads_design(text, source="stiff")


def test_the_stiff_paper_variant_agrees_with_fine_rk4(stiff_paper) -> None:
    """0.3 s at rtol 1e-7: within 10 rtol of RK4 at h = 1e-3/320 s on the trajectory's scale (measured 2.0e-7,
    the error of its Dormand-Prince start), switched once, with a quarter of rk45's evaluations (measured 1565
    against 6374: the filter's pole at -1e4 holds rk45 near h = 3.3e-4 s). At rtol 1e-8 over 0.3 s it does not
    switch: accuracy, not stability, then limits Dormand-Prince's steps (docs/codegen.md)."""
    loop = build_closed_loop(stiff_paper)
    ref = simulate_c(stiff_paper, 0.3, 1e-3 / 320, output_step=1e-3, loop=loop)
    tol = {"rtol": 1e-7, "atol": 1e-9}
    auto = simulate_c(stiff_paper, 0.3, 1e-3, output_step=1e-3, loop=loop, method="auto", **tol)
    rk45 = simulate_c(stiff_paper, 0.3, 1e-3, output_step=1e-3, loop=loop, method="rk45", **tol)
    assert auto.method == "auto" and not auto.diverged and auto.w.shape == ref.w.shape
    assert float(np.abs(auto.w - ref.w).max() / np.abs(ref.w).max()) <= 1e-6
    assert auto.counts["switches"] == 1 and auto.evaluations < rk45.evaluations / 2


def test_cli_simulate_c_auto(capsys, tmp_path) -> None:
    from mascot.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--backend", "c", "--method", "auto", "--t-final", "0.2", "--no-lyapunov", "--json",
              "--out", str(tmp_path / "sim")])
    out, err = capsys.readouterr()
    assert int(exc.value.code or 0) == 0, err
    assert '"auto"' in json.dumps(json.loads(out))
    assert np.load(tmp_path / "sim" / "trajectory.npz", allow_pickle=False)["w"].shape[0] == 201
    assert load_design(None).name  # the embedded design the run used
