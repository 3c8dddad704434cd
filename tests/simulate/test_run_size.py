"""What a run keeps is estimated from the run's own plan, and only commands that run refuse (issue 25).

The references are the arithmetic of the plan written out by hand: a sample holds t,
y (N m), y^d (m), z¹ (N m) and u (N s), and every closed-loop state only for a run that
records them; 8 bytes a value; 4 GiB at most.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.limits import MAX_TRAJECTORY_BYTES
from mascot.design.loader import load_design
from mascot.simulate.run_size import check_runs, largest_fit, recorded_values, signal_values
from _paths import ROOT

RING = (ROOT / "examples" / "uav_ring1000.toml").read_text(encoding="utf-8")


def _mascot(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def ring20(tmp_path_factory) -> Path:
    """The 1000-agent ring with the paper's [simulation]: 20 s at 1e-4 s, a sample every 1e-3 s."""
    assert "t_final = 1.0" in RING
    p = tmp_path_factory.mktemp("ring") / "ring20.toml"
    p.write_text(RING.replace("t_final = 1.0", "t_final = 20.0"), encoding="utf-8")
    return p


def test_the_values_of_a_sample_by_hand():
    d = load_design(ROOT / "examples" / "jin2023_uav.toml")
    # N = 4, m = s = 3: 1 + 12 + 3 + 12 + 12 = 40; states: 4 x (6 x + 3 filter + 6 eta + 21 W) = 144
    assert signal_values(d) == 40
    assert recorded_values(d, False) == 40 and recorded_values(d, True) == 40 + 144


def test_a_plan_that_records_states_is_refused_and_one_of_signals_is_not(ring20):
    d = load_design(ring20)
    # the audited run keeps every state: (9004 + 36000) + 9004 values x 20001 samples x 8 bytes = 8.05 GiB
    assert 20001 * (9004 + 36000 + 9004) * 8 > MAX_TRAJECTORY_BYTES
    with pytest.raises(DesignError, match=r"simulation.t_final: .*8\.05 GiB \(20001 samples x 54008 values"):
        check_runs(d, 20.0, 1e-4, 1e-3, [True, False])
    # signals only, both runs: 2 x 9004 values x 20001 x 8 = 2.68 GiB
    assert 20001 * 2 * 9004 * 8 < MAX_TRAJECTORY_BYTES
    check_runs(d, 20.0, 1e-4, 1e-3, [False, False])
    with pytest.raises(UsageError, match="--output-step: "):
        check_runs(d, 20.0, 1e-4, 1e-3, [True, True], option="--output-step")
    T, dt = largest_fit(d, 20.0, 1e-4, 1e-3, [True, False])
    check_runs(d, T, 1e-4, 1e-3, [True, False])  # what it proposes fits, and one sample more does not
    with pytest.raises(DesignError):
        check_runs(d, T + 1e-3, 1e-4, 1e-3, [True, False])
    check_runs(d, 20.0, 1e-4, dt, [True, False])
    with pytest.raises(DesignError):
        check_runs(d, 20.0, 1e-4, dt - 1e-4, [True, False])


@pytest.mark.subprocess
@pytest.mark.slow
def test_check_accepts_the_large_design_and_simulate_says_what_to_change(ring20, tmp_path):
    r = _mascot("check", str(ring20))
    assert r.returncode in (0, 1) and "Verdict" in r.stdout and "GiB" not in r.stderr, r.stderr
    # the compiled runs record signals only (the audited one w at its audit samples too): 2.68 GiB, accepted;
    # with every state stored, (9004 + 36000) x 2 values x 20001 x 8 bytes = 13.4 GiB is refused before any run
    assert 20001 * 2 * (9004 + 36000) * 8 / 2**30 == pytest.approx(13.4, abs=0.05)
    r = _mascot("simulate", str(ring20), "--backend", "c", "--full-trajectory", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    for fragment in ("simulation.t_final: ", "13.4 GiB", "without --full-trajectory"):
        assert fragment in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()
    # the python backend keeps every state of both runs: refused, and it says what would fit
    r = _mascot("simulate", str(ring20), "--backend", "python", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "13.4 GiB" in r.stderr and "--t-final" in r.stderr, r.stderr
    r = _mascot("report", str(ring20), "--backend", "python", "-o", str(tmp_path / "r.pdf"))
    assert r.returncode == 2 and "simulation.t_final: " in r.stderr and "--no-simulate" in r.stderr, r.stderr
    r = _mascot("codegen", str(ring20), "-o", str(tmp_path / "gen"), "--build", "--full-validation")
    assert r.returncode == 2 and "--full-validation: " in r.stderr and "GiB" in r.stderr, r.stderr
    assert not (tmp_path / "gen").exists() or not any((tmp_path / "gen").iterdir())


@pytest.mark.subprocess
@pytest.mark.parametrize("value, fragment", [("0", "expected a number > 0"), ("nan", "expected a finite number"),
                                             ("0.00015", "not a multiple of the step"),
                                             ("30", "longer than t_final")])
def test_bad_output_steps_are_refused(value, fragment, tmp_path):
    r = _mascot("simulate", "--output-step", value, "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.startswith("error: --output-step: ") and fragment in r.stderr, r.stderr


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_output_step_spaces_the_samples(tmp_path):
    import numpy as np

    r = _mascot("simulate", "--t-final", "0.05", "--output-step", "0.005", "--backend", "python", "--no-lyapunov",
                "--no-observer", "--out", str(tmp_path / "o"), "--json")
    assert r.returncode == 0, r.stderr
    t = np.load(tmp_path / "o" / "trajectory.npz")["t"]
    assert np.allclose(t, 0.005 * np.arange(11), rtol=0, atol=1e-12)  # 0, 0.005, ..., 0.05
