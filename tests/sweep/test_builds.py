"""Sweeps with the C backend: one compiled simulator per build design (mascot.sweep.builds).

A Monte Carlo over the disturbance phases and initial states of
examples/jin2023_uav_phases.toml must compile once, give the same rows serially and on
a LocalCluster of 2 worker processes, and agree with the python (CasADi RK4) backend,
an independent implementation of the same closed loop, to round-off.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import pytest


from mascot.sweep import expand, loads_sweep, parse_key, run_sweep
from mascot.sweep.builds import SimBuild, prepare_simulator, runtime_key
from mascot.sweep.cases import _plant_only

from _cache import build_cache
from _paths import ROOT

EXAMPLES = ROOT / "examples"
PHASES = EXAMPLES / "jin2023_uav_phases.toml"
needs_cc = pytest.mark.build

MC = f"""
name = "t-phases"
base = {str(PHASES)!r}
mode = "monte-carlo"
samples = 4
seed = 3
[[vary]]
key = "agents[1].parameters.ph1"
uniform = {{ low = 0.0, high = 6.283185307179586 }}
[[vary]]
key = "agents[4].parameters.ph3"
uniform = {{ low = 0.0, high = 6.283185307179586 }}
[[vary]]
key = "agents[3].initial_state[2]"
uniform = {{ low = 5.0, high = 15.0 }}
[run]
what = "simulate"
t_final = 0.4
variant = "tracking"
backend = "c"
"""


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    with build_cache(tmp_path_factory.mktemp("sweep-cache")) as root:
        yield root


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def _rows(path: Path):
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def test_runtime_keys_are_initial_states_and_plant_only_parameters():
    base = tomllib.loads(PHASES.read_text())
    only = _plant_only(base)
    assert only == {"ph1", "ph2", "ph3"}
    runtime = {"agents[1].parameters.ph1": True, "agents[2].initial_state[1]": True,
               "agents[2].initial_state": True, "network.leakage": False, "controller.C[1]": False,
               "system.parameters.arm": False,  # the model's G uses it: structural
               "system.parameters.I_phi": False, "agents[1].parameters.new": False,  # not in the base
               "agents[9].initial_state[1]": False, "graph.pinning[1]": False}
    for key, want in runtime.items():
        assert runtime_key(parse_key(key), base, only) is want, key


def test_build_designs_group_cases_by_their_structural_keys(tmp_path):
    mc = expand(loads_sweep(MC))
    assert len({c.build for c in mc}) == 1 and mc[0].build == mc[1].build != mc[0].text
    grid = MC.replace('mode = "monte-carlo"\nsamples = 4\nseed = 3\n', "")
    grid = grid.split("[[vary]]")[0] + """[[vary]]
key = "network.leakage"
values = [2.0, 3.0]
[[vary]]
key = "agents[1].parameters.ph1"
values = [0.0, 1.0, 2.0]
[run]
what = "simulate"
backend = "c"
"""
    cases = expand(loads_sweep(grid))
    assert len(cases) == 6 and len({c.build for c in cases}) == 2  # one build per leakage value
    for c in cases:
        build = tomllib.loads(c.build)
        assert build["network"]["leakage"] == c.values["network.leakage"]
        assert build["agents"][0]["parameters"]["ph1"] == 0.0  # the base's: a runtime input
    # check-only sweeps never build: every case is its own build design
    assert all(c.build == c.text for c in expand(loads_sweep(grid.replace('what = "simulate"', 'what = "check"'))))


@pytest.mark.dask
@pytest.mark.slow
@needs_cc
def test_monte_carlo_compiles_once_and_matches_serial_cluster_and_python(tmp_path):
    p = tmp_path / "mc.toml"
    p.write_text(MC)
    serial = run_sweep(p, tmp_path / "serial.parquet", serial=True)
    dask = run_sweep(p, tmp_path / "dask.parquet", workers=2)  # 2 worker processes
    assert serial["simulators_built"] == dask["simulators_built"] == 1
    assert serial["failed"] == dask["failed"] == 0
    rows = _rows(tmp_path / "serial.parquet")
    assert _strip(rows) == _strip(_rows(tmp_path / "dask.parquet"))
    assert {r["backend"] for r in rows} == {"c"}
    assert len({r["tracking_error_percent"] for r in rows}) == 4  # the phases and x(0) matter
    py = tmp_path / "py.toml"
    py.write_text(MC.replace('backend = "c"', 'backend = "python"'))
    run_sweep(py, tmp_path / "py.parquet", serial=True)
    ref = {r["case"]: r for r in _rows(tmp_path / "py.parquet")}
    for r in rows:
        for k in ("tracking_error_percent", "consensus_error_percent"):
            assert r[k] == pytest.approx(ref[r["case"]][k], rel=1e-9), (r["case"], k)


@needs_cc
def test_a_shipped_simulator_runs_without_the_cache(tmp_path, monkeypatch):
    build = prepare_simulator(PHASES.read_text(), "tracking")
    assert isinstance(build, SimBuild) and build.exe[:4] == b"\x7fELF"
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path / "empty"))  # a remote worker: no cache of its own
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    (tmp_path / "tmp").mkdir()
    folder = build.folder()
    assert folder.is_relative_to(tmp_path / "tmp") and os.access(folder / "mascot_sim", os.X_OK)
    assert build.folder() == folder  # written once
    from mascot.simulate.compiled.backend import simulate_c
    from mascot.design.loader import load_design

    res = simulate_c(load_design(PHASES), 0.05, 1e-4, variant="tracking", project=folder)
    assert not res.diverged and res.t[-1] == pytest.approx(0.05)


@pytest.mark.dask
@pytest.mark.parametrize("how", [{"serial": True}, {"workers": 2, "processes": False}], ids=["serial", "cluster"])
def test_a_failed_build_is_recorded_in_its_cases(tmp_path, monkeypatch, how):
    # on a LocalCluster the build runs in a thread of this process while the cluster starts
    import mascot.sweep.run as run_mod

    def broken(text, variant, runtime_keys=()):
        raise RuntimeError("no compiler here")

    monkeypatch.setattr(run_mod, "prepare_simulator", broken)
    monkeypatch.setattr(run_mod, "_backend", lambda run: run["backend"])
    p = tmp_path / "mc.toml"
    p.write_text(MC)
    s = run_sweep(p, tmp_path / "r.csv", **how)
    assert s["cases"] == 4 and s["failed"] == 4
    assert (tmp_path / "r.csv").read_text().count("RuntimeError: no compiler here") == 4


@pytest.mark.dask
@pytest.mark.slow
@needs_cc
def test_on_a_remote_scheduler_the_build_is_a_task_and_rows_equal_serial(tmp_path):
    # --scheduler: the simulator (and the cases' runtime plan) is built by a task on a worker and
    # shipped to the others as its result, pickled; the rows equal a serial run's
    import logging

    from dask.distributed import LocalCluster

    p = tmp_path / "mc.toml"
    p.write_text(MC)
    serial = run_sweep(p, tmp_path / "serial.parquet", serial=True)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        remote = run_sweep(p, tmp_path / "remote.parquet", scheduler=cluster.scheduler_address)
    assert remote["simulators_built"] == serial["simulators_built"] == 1 and remote["failed"] == 0
    assert _strip(_rows(tmp_path / "remote.parquet")) == _strip(_rows(tmp_path / "serial.parquet"))
