"""Work is estimated before it is done: requests that would not finish here are refused at once.

Each case below hung, aborted or ran out of memory on main before the limits
(docs/limits.md): the reference is the arithmetic of the request itself (steps =
t_final / step, the trajectory's bytes = samples x states x 8), written out here, not
the code's own numbers. Every refusal must come back promptly (a subprocess timeout
turns a regression into a failure instead of a hang), with exit 2 and one line naming
the key or the option.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.limits import (MAX_STATE_STEPS, MAX_STEPS, MAX_TRAJECTORY_BYTES, check_run_size,
                                  check_topologies)
from _paths import ROOT

EXAMPLE = (ROOT / "examples" / "jin2023_uav.toml").read_text(encoding="utf-8")


def _mascot(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, timeout=timeout)


def _one_line(r: subprocess.CompletedProcess, fragment: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    assert r.stderr.count("\n") == 1 and fragment in r.stderr, r.stderr


def _design(tmp_path: Path, old: str, new: str) -> Path:
    assert old in EXAMPLE
    p = tmp_path / "d.toml"
    p.write_text(EXAMPLE.replace(old, new, 1), encoding="utf-8")
    return p


def test_the_estimates_are_the_arithmetic_of_the_request():
    # the paper example: 144 states, 20 s at 1e-4 s: 2e5 steps, 2.9e7 state-steps, 20001 samples = 23 MB
    check_run_size(144, 20.0, 1e-4, 1e-3)
    with pytest.raises(DesignError, match=r"simulation.step: 1e\+09 integration steps"):
        check_run_size(144, 1e5, 1e-4, key="simulation.step")  # 1e5 / 1e-4 = 1e9 > 1e8
    states = MAX_STATE_STEPS // 10_000 + 1  # 1e4 steps of this many states: just above the state-step limit
    with pytest.raises(UsageError, match="state-steps"):
        check_run_size(states, 1.0, 1e-4, option="--t-final")
    states = MAX_TRAJECTORY_BYTES // (20001 * 8) + 1  # 20001 samples of this many states: just above 4 GiB
    with pytest.raises(UsageError, match="GiB"):
        check_run_size(states, 20.0, 1e-3, 1e-3, option="--t-final")
    assert MAX_STEPS == 100_000_000
    with pytest.raises(DesignError, match="faults: 6000 distinct topologies of 1000 x 1000 need 44.7 GiB"):
        check_topologies(6000, 1000)  # 6000 * 1000 * 1000 * 8 bytes = 44.7 GiB


@pytest.mark.subprocess
@pytest.mark.parametrize("args, fragment", [
    (["simulate", "--t-final", "1e12"], "--t-final: 1e+16 integration steps"),
    (["simulate", "--step", "1e-12"], "--step: 2e+13 integration steps"),
    (["sweep", str(ROOT / "examples" / "sweeps" / "gains.toml"), "--workers", "100000"], "--workers: must be between 1"),
])
@pytest.mark.slow
def test_options_beyond_the_limits_are_refused_at_once(args, fragment, tmp_path):
    _one_line(_mascot(*args, "--out" if args[0] == "simulate" else "-o",
                      str(tmp_path / ("o" if args[0] == "simulate" else "r.parquet"))), fragment)


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_long_horizon_is_refused_by_the_commands_that_run_it_not_by_check(tmp_path):
    long = _design(tmp_path, "t_final = 20.0", "t_final = 1e5")  # 1e5 / 1e-4 = 1e9 steps > 1e8
    r = _mascot("check", str(long))  # check integrates nothing: it answers (not feasible: exit 1)
    assert r.returncode == 1 and "Verdict" in r.stdout and r.stderr == "", r.stderr
    _one_line(_mascot("simulate", str(long), "--out", str(tmp_path / "o")), "simulation.t_final: 1e+09 integration steps")
    centres = "centers = { low = -3.0, high = 3.0, count = 7 }"
    _one_line(_mascot("check", str(_design(tmp_path, centres, centres.replace("count = 7", "count = 8000")))),
              "network.centers.count: expected at most 1000 centres")


@pytest.mark.subprocess
@pytest.mark.slow
def test_many_faults_on_many_agents_are_refused_before_the_topologies_are_built(tmp_path):
    ring = (ROOT / "examples" / "uav_ring1000.toml").read_text(encoding="utf-8")
    faults = "".join(f'\n[[faults]]\nkind = "link-loss"\nagents = [{1 + i % 999}, {2 + i % 999}]\n'
                     f'start = {0.0003 * (i + 1):.4f}\nend = {0.0003 * (i + 1) + 0.0002:.4f}\n' for i in range(3000))
    p = tmp_path / "ring_faults.toml"
    p.write_text(ring + faults, encoding="utf-8")
    _one_line(_mascot("check", str(p), timeout=300), "faults: ")


@pytest.mark.subprocess
def test_a_monte_carlo_of_a_million_samples_is_refused(tmp_path):
    p = tmp_path / "mc.toml"
    p.write_text('name = "big"\nmode = "monte-carlo"\nsamples = 1000000\n[[vary]]\n'
                 'key = "network.leakage"\nuniform = { low = 1.0, high = 3.0 }\n[run]\nwhat = "check"\n')
    _one_line(_mascot("sweep", str(p), "-o", str(tmp_path / "r.parquet")), "samples: must be between 1 and 100000")


@pytest.mark.subprocess
@pytest.mark.parametrize("old, new, key", [
    ("k = 2.0", "k = 1e308", "controller.k: expected a magnitude at most 1e+12"),
    ("filter_time_constants = [0.01]", "filter_time_constants = [1e-308]", "controller.filter_time_constants"),
    ("[0, 1, 1, 0],", "[0, 1e308, 1, 0],", "graph.adjacency"),
])
@pytest.mark.slow
def test_extreme_magnitudes_are_refused_naming_the_key(tmp_path, old, new, key):
    r = _mascot("check", str(_design(tmp_path, old, new)))
    _one_line(r, key)
    assert "Traceback" not in r.stderr and "Warning" not in r.stderr
