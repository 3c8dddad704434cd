"""Ctrl-C never turns into a result: report and sweep stop, simulate keeps its partial result.

A real SIGINT (``signal.raise_signal``: Python's own handler raises KeyboardInterrupt in
the main thread, as for a Ctrl-C) is raised at a chosen point inside the run, not after
a delay, so every test is deterministic: between two chunks of the integration (inside
the simulation's own handler), in the Lyapunov audit, while the figures are drawn. The
references are independent runs without an interrupt (a fresh serial sweep) and the files
read back from disk.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import numpy as np
import pytest

from mascot.cli import main


def _sigint(*args, **kwargs):
    signal.raise_signal(signal.SIGINT)
    raise AssertionError("SIGINT did not interrupt")  # pragma: no cover - the handler raises first


@pytest.fixture
def sigint_in_chunk(monkeypatch):
    """Arm a SIGINT at the next chunk the CasADi integrator keeps (mascot.simulate.simulation._take)."""
    import mascot.simulate.simulation as sim

    real, armed = sim._take, []

    def take(run, block, limit):
        if armed:
            armed.clear()
            _sigint()
        return real(run, block, limit)

    monkeypatch.setattr(sim, "_take", take)
    return armed


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


def test_an_interrupted_run_is_not_returned_as_finished(sigint_in_chunk):
    from mascot.design.loader import load_design
    from mascot.simulate.backends import simulate_design

    design = load_design()
    kw = dict(variant="tracking", observer=True, network=True, t_final=0.05, step=1e-4, output_step=1e-3)
    sigint_in_chunk.append(1)
    with pytest.raises(KeyboardInterrupt):
        simulate_design(design, **kw)
    sigint_in_chunk.append(1)
    run = simulate_design(design, partial=True, **kw)
    assert run.result.interrupted and run.result.t[-1] < 0.05


def test_report_interrupted_in_a_simulation_exits_130_and_writes_nothing(sigint_in_chunk, capsys, tmp_path):
    sigint_in_chunk.append(1)
    code, _, err = _cli(capsys, "report", "-o", str(tmp_path / "r.pdf"), "--backend", "python")
    assert code == 130 and err.strip() == "interrupted"
    assert list(tmp_path.iterdir()) == []  # no PDF, no partial file


SWEEP = """
name = "interrupt"
mode = "grid"
[[vary]]
key = "agents[1].initial_state[1]"
values = [0.0, 0.5, 1.0]
[run]
what = "simulate"
t_final = 0.02
backend = "python"
variant = "tracking"
"""


def _rows(path: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return [{k: v for k, v in r.items() if k != "wall_time"} for r in pq.read_table(path).to_pylist()]


def test_serial_sweep_interrupted_in_a_case_stops_and_keeps_the_journal_clean(sigint_in_chunk, tmp_path,
                                                                             monkeypatch):
    from mascot.sweep.journal import journal_path
    from mascot.sweep.run import run_sweep

    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "r.parquet"

    def progress(done: int, total: int) -> None:
        if done == 1:  # the first case is finished: interrupt the second one mid-run
            sigint_in_chunk.append(1)

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, serial=True, progress=progress)
    lines = journal_path(out).read_text().splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["case"] == 1  # the interrupted case is not recorded
    assert not out.exists()  # no results table from an interrupted sweep
    monkeypatch.undo()  # the rerun without interrupts resumes: 2 cases run, 1 skipped
    again = run_sweep(sweep, out, serial=True)
    assert again["ran"] == 2 and again["skipped"] == 1
    fresh = run_sweep(sweep, tmp_path / "fresh.parquet", serial=True)
    assert fresh["ran"] == 3 and _rows(out) == _rows(tmp_path / "fresh.parquet")


def _partial_files_ok(folder: Path) -> dict:
    from mascot.simulate.simulation import load_npz

    names = sorted(p.name for p in folder.iterdir())
    assert not [n for n in names if n.endswith((".tmp", ".partial")) or n.startswith(".")], names
    summary = json.loads((folder / "metrics.json").read_text())
    res, _ = load_npz(folder / "trajectory.npz")
    assert res.t.size >= 1 and np.all(np.isfinite(res.w))
    return summary


@pytest.mark.slow
def test_simulate_interrupted_in_the_run_keeps_the_partial_run(sigint_in_chunk, capsys, tmp_path):
    sigint_in_chunk.append(1)
    code, out, _ = _cli(capsys, "simulate", "--variant", "tracking", "--t-final", "0.05", "--json",
                        "--out", str(tmp_path / "o"))
    summary = _partial_files_ok(tmp_path / "o")
    assert code == 130 and json.loads(out)["interrupted"] and summary["stopped"].startswith("the run with")
    assert summary["lyapunov"] is None and summary["lyapunov_note"] == "not audited: interrupted"


def test_simulate_interrupted_in_the_audit_or_the_figures_keeps_the_runs(monkeypatch, capsys, tmp_path):
    import mascot.reports.paper_figures as figures
    import mascot.simulate.lyapunov_audit as audit

    monkeypatch.setattr(audit, "run_audit", _sigint)
    code, out, _ = _cli(capsys, "simulate", "--variant", "tracking", "--t-final", "0.02", "--json",
                        "--out", str(tmp_path / "a"))
    summary = _partial_files_ok(tmp_path / "a")
    assert code == 130 and summary["stopped"] == "the Lyapunov audit" and summary["comparison"] is not None
    monkeypatch.undo()
    monkeypatch.setattr(figures, "write_figures", _sigint)
    code, out, _ = _cli(capsys, "simulate", "--variant", "tracking", "--t-final", "0.02", "--no-lyapunov",
                        "--json", "--out", str(tmp_path / "f"))
    summary = _partial_files_ok(tmp_path / "f")
    assert code == 130 and summary["stopped"] == "drawing the figures"


def test_writes_hold_a_ctrl_c_until_the_files_are_complete(monkeypatch, tmp_path):
    """A SIGINT inside the trajectory write is held: the file is complete, then the interrupt is reported."""
    import mascot.simulate_cmd as cmd

    done = []
    with pytest.raises(KeyboardInterrupt):
        with cmd._deferred_interrupt():
            signal.raise_signal(signal.SIGINT)
            done.append("after the signal")  # still runs: the signal is held
    assert done == ["after the signal"]
