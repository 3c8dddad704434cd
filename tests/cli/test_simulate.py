"""Tests of ``mascot simulate`` (mascot.cli, mascot.simulate_cmd), run in-process via main().

The closed loop is replaced by the hand-made PD loop of tests/support/_handmade.py (its errors
are known in closed form) except in the last test, which runs the paper example for
0.05 s. Exit codes: 0 ok, 1 diverged, 2 bad input (one stderr line).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from _handmade import blowup_loop, tracking_loop
from mascot.simulate.output_grid import output_step_for
from mascot.simulate_cmd import default_out_dir, sanitise
from _cli import run_main


def _fake_builder(diverge: bool = False):
    def build(design, variant=None, *, observer=True, network=True):
        loop = blowup_loop() if diverge else tracking_loop(N=2, m=2, kp=9.0 if observer else 1.0,
                                                             kd=6.0 if observer else 1.0)
        return replace(loop, observer=observer, network=network, variant=variant or "as-printed")
    return build


@pytest.fixture
def fake_loop(monkeypatch):
    import mascot.symbolic.closed_loop as cl

    monkeypatch.setattr(cl, "build_closed_loop", _fake_builder())
    # the hand-made loop is not a design's closed loop: V of (68) cannot be built for it
    import mascot.simulate.lyapunov_audit as la

    monkeypatch.setattr(la, "run_audit", lambda *a, **k: None)


def _run(capsys, *args: str) -> tuple[int, str, str]:
    return run_main(capsys, *args)


@pytest.mark.slow
def test_json_keys_files_and_claims(fake_loop, capsys, tmp_path) -> None:
    out = tmp_path / "run"
    code, stdout, err = _run(capsys, "simulate", "--t-final", "2", "--step", "1e-3", "--json", "--out", str(out))
    assert code == 0, err
    doc = json.loads(stdout)
    for key in ("design", "variant", "observer", "network", "t_final", "steps", "diverged", "diverged_at",
                "metrics", "claims", "out", "comparison"):
        assert key in doc
    assert doc["design"] == "jin2023-uav-attitude" and doc["variant"] == "as-printed"
    assert doc["observer"] is True and doc["network"] is True and doc["diverged"] is False
    assert doc["diverged_at"] is None and doc["steps"] == 2000 and doc["t_final"] == 2.0
    assert doc["out"] == str(out) and err == ""  # quiet under --json: no progress bar
    for key in ("tracking_error_final", "consensus_error_final", "peak_input"):
        assert len(doc["metrics"][key]) == 2
    assert [c["name"] for c in doc["claims"]] == ["tracking_error_percent", "consensus_error_percent",
                                                  "network_only_error_percent"]
    assert set(doc["claims"][0]) >= {"name", "claimed", "computed", "agrees"}
    comp = doc["comparison"]
    assert comp["observer"] is False and [c["name"] for c in comp["claims"]] == ["network_only_error_percent"]
    # the comparison run is slower (k_p = 1): its final tracking error is larger
    assert max(comp["metrics"]["tracking_error_final"]) > max(doc["metrics"]["tracking_error_final"])
    names = {p.name for p in out.iterdir()}
    assert {"trajectory.npz", "trajectory_no_observer.npz", "metrics.json", "outputs.png", "tracking_error.png",
            "consensus_error.png", "control_input.png", "compare_tracking.png",
            "compare_consensus.png"} <= names
    assert json.loads((out / "metrics.json").read_text())["metrics"] == doc["metrics"]
    with np.load(out / "trajectory.npz") as z:
        assert z["y"].shape == (2001, 2, 2)


@pytest.mark.slow
def test_non_empty_dir_is_refused_unless_force(fake_loop, capsys, tmp_path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    code, stdout, err = _run(capsys, "simulate", "--t-final", "0.01", "--out", str(out), "--no-observer")
    assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1
    assert "--out" in err and "--force" in err
    code, _, err = _run(capsys, "simulate", "--t-final", "0.01", "--out", str(out), "--no-observer", "--force",
                        "--json")
    assert code == 0, err
    assert (out / "keep.txt").exists() and (out / "trajectory.npz").exists()
    assert not (out / "trajectory_no_observer.npz").exists()  # --no-observer: one run only
    first = (out / "tracking_error.png").read_bytes()
    code, stdout, _ = _run(capsys, "simulate", "--t-final", "0.01", "--out", str(out), "--no-observer", "--force",
                           "--json")
    assert (out / "tracking_error.png").read_bytes() == first  # deterministic figures
    doc = json.loads(stdout)
    assert doc["comparison"] is None and doc["observer"] is False
    assert [c["name"] for c in doc["claims"]] == ["network_only_error_percent"]


@pytest.mark.parametrize("args, key", [
    (["--t-final", "-1"], "--t-final"),
    (["--t-final", "nan"], "--t-final"),
    (["--step", "0"], "--step"),
    (["--t-final", "0.01", "--step", "0.1"], "--step"),
    (["--method", "euler"], "--method"),
])
def test_bad_options_exit_2_naming_the_option(fake_loop, capsys, tmp_path, args, key) -> None:
    code, stdout, err = _run(capsys, "simulate", "--out", str(tmp_path / "x"), *args)
    assert code == 2 and stdout == ""
    assert len(err.strip().splitlines()) == 1 and key in err
    assert not (tmp_path / "x").exists()


def test_divergence_exits_1(monkeypatch, capsys, tmp_path) -> None:
    import mascot.symbolic.closed_loop as cl

    monkeypatch.setattr(cl, "build_closed_loop", _fake_builder(diverge=True))
    code, stdout, _ = _run(capsys, "simulate", "--t-final", "2", "--step", "1e-2", "--no-observer", "--json",
                           "--no-lyapunov", "--out", str(tmp_path / "d"))
    doc = json.loads(stdout)
    assert code == 1 and doc["diverged"] is True and 0.9 <= doc["diverged_at"] <= 1.1
    assert doc["diverged_agent"] == 1 and (tmp_path / "d" / "trajectory.npz").exists()


@pytest.mark.slow
def test_ctrl_c_writes_the_partial_run_and_exits_130(fake_loop, monkeypatch, capsys, tmp_path) -> None:
    import mascot.simulate.simulation as sim

    real = sim.simulate

    def interrupted(loop, t_final, step, **kw):
        def progress(t):
            if t >= 0.2:
                raise KeyboardInterrupt
        return real(loop, t_final, step, **{**kw, "progress": progress, "chunk_steps": 100})

    monkeypatch.setattr(sim, "simulate", interrupted)
    code, stdout, _ = _run(capsys, "simulate", "--t-final", "1", "--step", "1e-3", "--json", "--out",
                           str(tmp_path / "i"))
    doc = json.loads(stdout)
    assert code == 130 and doc["interrupted"] is True and doc["comparison"] is None
    assert doc["t_end"] == pytest.approx(0.2) and (tmp_path / "i" / "trajectory.npz").exists()


@pytest.mark.slow
def test_human_output_and_default_out_dir(fake_loop, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, err = _run(capsys, "simulate", "--t-final", "0.01", "--no-observer", "--no-network")
    assert code == 0, err
    expected = tmp_path / "jin2023-uav-attitude-simulation" / "as-printed"  # one folder per design, here
    assert (expected / "metrics.json").exists()
    assert "final window" in stdout and f"wrote jin2023-uav-attitude-simulation/as-printed ({expected})" in stdout
    doc = json.loads((expected / "metrics.json").read_text())
    assert doc["network"] is False and doc["claims"] == []  # claims are decided on their configuration only


def test_helpers() -> None:
    assert sanitise("a b/c:d.e-f_g") == "a_b_c_d.e-f_g" and sanitise("..") == "_" and sanitise("") == "_"
    assert str(default_out_dir("my design", "as printed")) == "my_design-simulation/as_printed"
    assert output_step_for(20.0, 1e-4) == pytest.approx(1e-3)
    assert output_step_for(20.0, 3e-4) == pytest.approx(9e-4)  # largest multiple of the step <= 1e-3
    assert output_step_for(20.0, 1e-2) == pytest.approx(1e-2)
    assert output_step_for(5e-4, 1e-4) == pytest.approx(5e-4)


@pytest.mark.slow
def test_paper_example_short_horizon(capsys, tmp_path) -> None:
    from mascot.design.loader import load_design
    from mascot.symbolic.closed_loop import build_closed_loop

    build_closed_loop(load_design(None))
    code, stdout, err = _run(capsys, "simulate", "--t-final", "0.05", "--json", "--out", str(tmp_path / "p"))
    assert code in (0, 1), err
    doc = json.loads(stdout)
    assert doc["steps"] == 500 and len(doc["metrics"]["peak_input"]) == 4
    lyap = doc["lyapunov"]  # the audit of (77) along the run with the observer
    assert [c["kappa_kind"] for c in lyap["checks"]] == ["printed", "rigorous"]
    assert lyap["checks"][0]["kappa"] == pytest.approx(-1399.0)  # test_check.py derives it by hand
    assert lyap["V_initial"] > 0 and (tmp_path / "p" / "lyapunov.png").exists()
    assert doc["comparison"]["observer"] is False
    assert {c["name"] for c in doc["claims"]} == {"tracking_error_percent", "consensus_error_percent",
                                                   "network_only_error_percent"}
