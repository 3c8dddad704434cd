"""Tests of mascot.sweep: the sweep format, case expansion, serial vs dask runs, resume, the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mascot.kernel.errors import DesignError
from mascot.sweep import expand, loads_sweep, parse_key, run_sweep, set_key
from mascot.sweep.cases import base_document
from _paths import ROOT

EXAMPLES = ROOT / "examples"

GRID = """
name = "t-grid"
[[vary]]
key = "network.leakage"
grid = { low = 1.0, high = 40.0, count = 3 }
[[vary]]
key = "network.learning_gain"
values = [10.0, 100.0]
[run]
what = "check"
"""

MC = """
name = "t-mc"
mode = "monte-carlo"
samples = 3
seed = 7
[[vary]]
key = "agents[2].initial_state[1]"
uniform = { low = 0.0, high = 10.0 }
[[vary]]
key = "network.leakage"
values = [2.0, -1.0]
[run]
what = "simulate"
t_final = 0.2
backend = "python"
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def _rows(path: Path):
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def test_parse_key_counts_items_from_1():
    assert parse_key("agents[2].initial_state[1]") == ("agents", 1, "initial_state", 0)
    assert parse_key("observer.gains[1][1]") == ("observer", "gains", 0, 0)
    for bad in ("controller.C[0]", "a..b", "[1]", "a.", "a b"):
        with pytest.raises(DesignError):
            parse_key(bad)


def test_set_key_replaces_and_names_missing_paths():
    doc, _ = base_document(loads_sweep(GRID), None)
    set_key(doc, "controller.C[1]", 150)
    set_key(doc, "observer.gains[1][2]", 80)
    assert doc["controller"]["C"] == [150, 200] and doc["observer"]["gains"] == [[100, 80]]
    with pytest.raises(DesignError, match=r"vary\[1\]\.key.*agents\[9\] does not exist"):
        set_key(doc, "agents[9].initial_state[1]", 0.0, where="vary[1].key")
    with pytest.raises(DesignError, match="not a list"):
        set_key(doc, "network.leakage[1]", 0.0)
    with pytest.raises(DesignError, match="does not exist"):
        set_key(doc, "nosuch.table", 1.0)


@pytest.mark.parametrize("text, fragment", [
    ('[[vary]]\nkey = "network.leakage"\nvalues = [1]\nextra = 1\n', "vary[1].extra: unknown key"),
    ('[[vary]]\nkey = "network.leakage"\n', "vary[1]: give exactly one of"),
    ('[[vary]]\nkey = "network.leakage"\ngrid = { low = 1, high = 2 }\n', "vary[1].grid.count: required"),
    ('[[vary]]\nkey = "network.leakage"\nuniform = { low = 1, high = 2 }\n', 'need mode = "monte-carlo"'),
    ('mode = "monte-carlo"\n[[vary]]\nkey = "network.leakage"\nvalues = [1]\n', "samples: mode"),
    ('mode = "random"\n[[vary]]\nkey = "network.leakage"\nvalues = [1]\n', "mode:"),
    ('[[vary]]\nkey = "network.leakage"\nvalues = [1]\n[run]\nwhat = "fly"\n', "run.what:"),
    ('[[vary]]\nkey = "network.leakage"\nvalues = [1]\n[run]\nt_final = -1\n', "run: t_final must be"),
    ('[[vary]]\nkey = "a"\nvalues = [1]\n[[vary]]\nkey = "a"\nvalues = [2]\n', "vary[2].key: key 'a' is already"),
    ('name = 1\n[[vary]]\nkey = "a"\nvalues = [1]\n', "name:"),
    ('base = "x.toml"\n', "vary: a sweep needs"),
    ('[[vary]]\nkey = "network.leakage"\nvalues = [1.0, nan]\n', "vary[1].values: values[2] holds nan"),
    ('[[vary]]\nkey = "agents[1].initial_state"\nvalues = [[0, 0, 0, 0, 0, -inf]]\n', "values[1] holds -inf"),
    ('[[vary]]\nkey = "agents[1].parameters"\nvalues = [{ c = { d = [inf] } }]\n', "values[1] holds inf"),
])
def test_bad_sweeps_name_the_key(text, fragment):
    with pytest.raises(DesignError) as e:
        loads_sweep(text, "s.toml")
    assert fragment in str(e.value) and "\n" not in str(e.value)


def test_a_non_finite_number_anywhere_in_a_case_is_refused_before_any_case_runs():
    spec = loads_sweep(GRID)
    base, _ = base_document(spec, None)
    base["claims"]["lambda_max_delta"] = float("nan")  # a base that bypassed the loader: the hash needs JSON
    with pytest.raises(DesignError, match=r"vary: case 1: cannot write the design as TOML and JSON"):
        expand(spec, None, base)


def test_grid_expansion_and_hashes():
    spec = loads_sweep(GRID)
    cases = expand(spec)
    assert len(cases) == 6
    assert [c.values["network.leakage"] for c in cases[:2]] == [1.0, 1.0]  # first key varies slowest
    assert cases[1].values["network.learning_gain"] == 100.0
    assert tomllib.loads(cases[5].text)["network"]["leakage"] == 40.0
    assert len({c.hash for c in cases}) == 6
    assert [c.hash for c in expand(spec)] == [c.hash for c in cases]  # deterministic


def test_monte_carlo_is_seeded():
    a = expand(loads_sweep(MC))
    b = expand(loads_sweep(MC.replace("seed = 7", "seed = 8")))
    assert [c.hash for c in a] == [c.hash for c in expand(loads_sweep(MC))]
    assert [c.values for c in a] != [c.values for c in b]
    assert all(0.0 <= c.values["agents[2].initial_state[1]"] <= 10.0 for c in a)


def test_base_relative_to_sweep_file_and_bad_key(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "design.toml").write_text((EXAMPLES / "jin2023_uav.toml").read_text())
    p = _write(tmp_path / "sub", 'base = "../design.toml"\n' + GRID)
    assert len(expand(loads_sweep(p.read_text()), p)) == 6
    bad = _write(tmp_path, GRID.replace("network.learning_gain", "agents[7].initial_state[1]"))
    with pytest.raises(DesignError, match=r"vary\[2\]\.key"):
        run_sweep(bad, tmp_path / "r.parquet", serial=True)
    missing = _write(tmp_path, 'base = "nope.toml"\n' + GRID, "m.toml")
    with pytest.raises(DesignError, match="base"):
        run_sweep(missing, tmp_path / "r.parquet", serial=True)


@pytest.mark.dask
@pytest.mark.slow
def test_serial_equals_local_cluster_and_rerun_skips(tmp_path):
    p = _write(tmp_path, GRID)
    serial = run_sweep(p, tmp_path / "serial.parquet", serial=True)
    assert serial["cases"] == 6 and serial["ran"] == 6 and serial["failed"] == 0
    assert Path(serial["figure"]).is_file()  # the 2-key κ map
    dask = run_sweep(p, tmp_path / "dask.parquet", workers=2, processes=False, batch=2)
    assert dask["ran"] == 6
    assert _strip(_rows(tmp_path / "serial.parquet")) == _strip(_rows(tmp_path / "dask.parquet"))
    again = run_sweep(p, tmp_path / "dask.parquet", workers=2, processes=False)
    assert again["ran"] == 0 and again["skipped"] == 6
    assert len(_rows(tmp_path / "dask.parquet")) == 6


@pytest.mark.dask
@pytest.mark.slow
def test_simulate_cases_failures_are_recorded_and_match_on_the_cluster(tmp_path):
    p = _write(tmp_path, MC)
    serial = run_sweep(p, tmp_path / "serial.csv", serial=True)
    dask = run_sweep(p, tmp_path / "dask.parquet", workers=2, processes=False)
    rows_s = {r["hash"]: r for r in _rows_csv(tmp_path / "serial.csv")}
    rows_d = _rows(tmp_path / "dask.parquet")
    assert serial["cases"] == dask["cases"] == 3
    bad = [r for r in rows_d if r["error"]]
    good = [r for r in rows_d if not r["error"]]
    assert all("leakage" in r["error"] for r in bad)  # leakage = -1 is refused by the loader, recorded
    assert good, "no valid case drawn"
    for r in good:
        assert r["diverged"] is False and r["backend"] == "python"
        assert r["tracking_error_percent"] > 0
        assert float(rows_s[r["hash"]]["tracking_error_percent"]) == pytest.approx(r["tracking_error_percent"],
                                                                                    rel=1e-12)
    assert dask["failed"] == len(bad) == serial["failed"]
    assert Path(dask["figure"]).is_file()


def _rows_csv(path: Path):
    import csv

    with path.open() as f:
        return list(csv.DictReader(f))


def test_examples_expand():
    assert len(expand(loads_sweep((EXAMPLES / "sweeps" / "gains.toml").read_text()), EXAMPLES / "sweeps" / "gains.toml")) == 400
    mc = EXAMPLES / "sweeps" / "montecarlo.toml"
    assert len(expand(loads_sweep(mc.read_text()), mc)) == 200


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", "sweep", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


@pytest.mark.subprocess
@pytest.mark.slow
def test_cli_json_and_bad_input(tmp_path):
    p = _write(tmp_path, GRID)
    r = _cli(str(p), "-o", "out.csv", "--serial", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    assert j["cases"] == 6 and (tmp_path / "out.csv").is_file() and r.stderr == ""
    r = _cli(str(p), "-o", "out.xlsx", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "-o" in r.stderr
    bad = _write(tmp_path, GRID + "typo = 1\n", "bad.toml")
    r = _cli(str(bad), cwd=tmp_path)
    assert r.returncode == 2 and "typo: unknown key" in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.dask
def test_an_existing_cluster_by_its_scheduler_address(tmp_path):
    """--scheduler: the sweep's own Client on a cluster it did not start (and does not close)."""
    import logging

    from dask.distributed import LocalCluster

    p = _write(tmp_path, GRID)
    run_sweep(p, tmp_path / "serial.parquet", serial=True)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        s = run_sweep(p, tmp_path / "remote.parquet", scheduler=cluster.scheduler_address)
        assert s["cluster"] == cluster.scheduler_address and s["ran"] == 6
        assert len(cluster.scheduler_info["workers"]) == 2  # still up after the sweep
    assert _strip(_rows(tmp_path / "serial.parquet")) == _strip(_rows(tmp_path / "remote.parquet"))


@pytest.mark.dask
@pytest.mark.slow
def test_a_lost_worker_s_cases_are_retried(tmp_path):
    """A worker process killed mid-sweep: Dask reruns its cases elsewhere; every row arrives, none failed."""
    import logging
    import os
    import signal

    from dask.distributed import Client, LocalCluster

    text = MC.replace("samples = 3", "samples = 6").replace('values = [2.0, -1.0]', 'values = [2.0, 3.0]')
    p = _write(tmp_path, text)
    run_sweep(p, tmp_path / "serial.parquet", serial=True)
    # no Client of the test's own is open while the sweep's runs: two Clients of one process sharing a
    # lost worker's futures made one case fail now and then ("Event ... bound to a different event loop")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.CRITICAL) as cluster:
        with Client(cluster) as client:
            pids = list(client.run(os.getpid).values())
        killed = []

        def progress(done: int, total: int) -> None:
            if done == 1 and not killed:  # one case finished: the workers are busy with the next ones
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        s = run_sweep(p, tmp_path / "dask.parquet", scheduler=cluster.scheduler_address, progress=progress)
        with Client(cluster) as client:
            client.wait_for_workers(2, timeout=60)
            assert pids[0] not in client.run(os.getpid).values()  # the nanny replaced the killed process
    assert killed and s["ran"] == 6 and s["failed"] == 0
    assert _strip(_rows(tmp_path / "serial.parquet")) == _strip(_rows(tmp_path / "dask.parquet"))


def test_rows_carry_the_rigorous_rate_and_its_binding_term(tmp_path):
    """Issue 26: a row says the rate the verdict rests on. Reference: mascot check of the same case written
    out by hand (the paper example with that leakage and learning gain)."""
    from mascot.design.loader import loads_design
    from mascot.verify.check import check_design

    p = _write(tmp_path, GRID.replace("count = 3", "count = 2"))
    run_sweep(p, tmp_path / "r.parquet", serial=True)
    text = (EXAMPLES / "jin2023_uav.toml").read_text(encoding="utf-8")
    assert "leakage = 2.0" in text and "learning_gain = 10.0" in text
    for row in _rows(tmp_path / "r.parquet"):
        lam, gam = row["network.leakage"], row["network.learning_gain"]
        rep = check_design(loads_design(text.replace("leakage = 2.0", f"leakage = {lam!r}")
                                        .replace("learning_gain = 10.0", f"learning_gain = {gam!r}")))
        assert row["kappa_rigorous"] == pytest.approx(rep.kappa_rigorous, rel=1e-12)
        b = rep.binding_rigorous
        assert row["binding_rigorous"] == f"{b.term} (agent {b.agent}, q = {b.subsystem})"
