"""`mascot synth` on the command line: exit codes, --json, -o/--force, solver failures."""

from __future__ import annotations

import json

import cvxpy as cp
import pytest

from mascot.cli import main

SCALAR = "tests/data/designs/feasible_scalar.toml"
KEYS = {"design", "feasible", "kappa", "kappa_rigorous", "constants", "certificate", "solver", "gains_changed", "out"}


def run(capsys, *args):
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def test_paper_is_certified_impossible(capsys):
    code, out, _ = run(capsys, "synth", "--json")
    s = json.loads(out)
    assert code == 1 and KEYS <= set(s) and s["feasible"] is False and s["out"] is None
    assert s["certificate"]["kind"] == "limiting_lmi" and s["solver"] == "CLARABEL"
    c = s["constants"][0]
    assert {"agent", "subsystem", "a", "b", "pi", "P", "Q"} <= set(c) and len(c["P"]) == 6
    assert s["kappa"] < 0 and s["gains_changed"] == []


def test_readable_output(capsys):
    code, out, _ = run(capsys, "synth")
    assert code == 1 and "Certificate (limiting_lmi)" in out and "1400" in out


@pytest.mark.slow
def test_write_check_and_force(capsys, tmp_path):
    out = tmp_path / "scalar_synth.toml"
    code, text, _ = run(capsys, "synth", SCALAR, "-o", str(out), "--json")
    s = json.loads(text)
    assert code == 0 and s["feasible"] and s["out"] == str(out) and s["check"]["feasible"]
    code, text, _ = run(capsys, "check", str(out), "--json", "--printed")
    assert code == 0 and json.loads(text)["kappa"] == pytest.approx(s["kappa"], rel=1e-6)
    before = out.read_text()
    code, _, err = run(capsys, "synth", SCALAR, "-o", str(out))
    assert code == 2 and "--force" in err and out.read_text() == before
    code, _, _ = run(capsys, "synth", SCALAR, "-o", str(out), "--force", "--json")
    assert code == 0


@pytest.mark.parametrize("args", [["synth", "no/such.toml"], ["synth", SCALAR, "--solver", "mosek"],
                                  ["synth", SCALAR, "--a-max", "0"], ["synth", SCALAR, "--pi-max", "0.4"],
                                  ["synth", SCALAR, "--target-kappa", "1"]])
def test_bad_input_exits_2(capsys, args):
    code, _, err = run(capsys, *args)
    assert code == 2 and err.startswith("error:")


def test_solver_error_exits_3(capsys, monkeypatch):
    def boom(self, *a, **k):
        raise cp.error.SolverError("boom")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    code, _, err = run(capsys, "synth", SCALAR)
    assert code == 3 and "CLARABEL" in err and "SCS" in err


def test_inaccurate_is_not_decided_not_infeasible(capsys, monkeypatch):
    # Every solve ends "optimal_inaccurate" (or "infeasible", impossible for these problems):
    # synth must fail with exit 3, never report "no constants" (exit 1).
    real = cp.Problem.solve

    for status in ("optimal_inaccurate", "infeasible"):
        def fake(self, *a, _status=status, **k):
            real(self, *a, **k)
            self._status = _status

        monkeypatch.setattr(cp.Problem, "solve", fake)
        code, _, err = run(capsys, "synth", "--solver", "scs")
        assert code == 3 and status in err


def test_per_agent_constants_are_written_per_agent(capsys, tmp_path):
    import tomli_w

    from _synth import scalar_doc

    src = tmp_path / "two.toml"
    src.write_text(tomli_w.dumps(scalar_doc(gains=(3.0, 2.0), gamma=10.0, lam=3.0, rules=2, k=2.0, C=50.0,
                                            agents={2: {"observer": {"gains": [[4.0, 1.0]]},
                                                        "network": {"leakage": 10.0}}})))
    out = tmp_path / "two_synth.toml"
    code, text, _ = run(capsys, "synth", str(src), "-o", str(out), "--json")
    s = json.loads(text)
    assert code == 0 and s["check"]["feasible"]
    import tomllib

    from mascot.design.loader import load_design

    doc = tomllib.loads(out.read_text())
    # The constants differ: agent 1's (the first of the most frequent) go to [analysis], agent 2 overrides.
    assert "analysis" not in doc["agents"][0] and doc["analysis"]["b"] != doc["agents"][1]["analysis"]["b"]
    agents = load_design(out).agents
    for c in s["constants"]:
        ag = agents[c["agent"] - 1].analysis
        assert (ag.a[c["subsystem"]], ag.b[c["subsystem"]], ag.pi[c["subsystem"]]) == (c["a"], c["b"], c["pi"])
