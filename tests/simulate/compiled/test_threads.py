"""Both cores (issue 32): ``mascot_sim -t THREADS`` evaluates the agents on several threads (OpenMP).

Reference: the same simulator on one thread. Each agent's rows of the right-hand side, and each
element of RK4's vector updates, are computed by one thread with the operations of the one-thread
code, so any number of threads must give the same bits (the test compares with ``array_equal``, not a
tolerance). Speed is measured by bench/bench_scale.py, not here.
"""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

from mascot.codegen.toolchain import openmp_flag
from mascot.design.loader import loads_design
from mascot.kernel.errors import UsageError
from mascot.simulate.compiled.backend import THREADS_MIN_AGENTS, default_threads
from mascot.simulate.compiled.build_cache import cached_build
from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
from mascot.simulate.compiled.simulator_process import run_simulator
from _paths import EXAMPLES

pytestmark = [pytest.mark.build, pytest.mark.skipif(not openmp_flag(), reason="the C compiler has no OpenMP")]


@pytest.fixture(scope="module")
def ring24(tmp_path_factory):
    """examples/uav_ring1000.toml with 24 agents: every agent kind (pinned or not) and uneven shares of 24
    over 5 threads."""
    text = re.sub(r"(?m)^agents = 1000", "agents = 24", (EXAMPLES / "uav_ring1000.toml").read_text())
    d = loads_design(text)
    folder = tmp_path_factory.mktemp("threads")
    return d, cached_build(d) / "mascot_sim", write_inputs(folder / "inputs.bin", runtime_inputs(d)), folder


@pytest.mark.parametrize("method", ["rk4", "rk45", "rodas5p", "auto", "vern6"])
def test_every_thread_count_gives_the_same_bits(ring24, method) -> None:
    d, exe, inputs, folder = ring24
    h = d.simulation.step
    tol = {} if method == "rk4" else {"rtol": 1e-8, "atol": 1e-10, "method": method}
    runs = {}
    for threads in (1, 2, 5):
        raw, _ = run_simulator(exe, folder / f"{method}{threads}.bin", h, 50, 20, inputs=inputs, threads=threads,
                               **tol)
        assert raw.status == 0
        runs[threads] = raw
    for threads in (2, 5):
        assert np.array_equal(runs[threads].w, runs[1].w) and np.array_equal(runs[threads].u, runs[1].u)
        assert runs[threads].steps == runs[1].steps and runs[threads].evals == runs[1].evals


def test_a_bad_thread_count_is_refused(ring24) -> None:
    _, exe, _, folder = ring24
    for bad in ("0", "65", "x"):
        p = subprocess.run([str(exe), "-t", bad, str(folder / "bad.bin"), "1e-4", "1", "1"], capture_output=True,
                           text=True)
        assert p.returncode == 2 and "THREADS" in p.stderr


def test_the_rule_and_its_override(monkeypatch) -> None:
    monkeypatch.delenv("MASCOT_THREADS", raising=False)
    assert default_threads(THREADS_MIN_AGENTS - 1) == 1
    assert default_threads(THREADS_MIN_AGENTS) >= 1
    monkeypatch.setenv("MASCOT_THREADS", "3")
    assert default_threads(4) == 3
    monkeypatch.setenv("MASCOT_THREADS", "two")
    with pytest.raises(UsageError, match="MASCOT_THREADS"):
        default_threads(4)
