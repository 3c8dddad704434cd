"""Tests of the `mascot check` command: exit codes, JSON, one-line errors on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from _paths import DESIGNS



def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.mark.subprocess
def test_check_paper_default_prints_verdict_and_exits_1():
    p = run("check")
    assert p.returncode == 1, p.stderr
    assert "NOT FEASIBLE" in p.stdout and "network" in p.stdout
    assert "5.78339" in p.stdout  # λ_max(Δ), see test_check.py for the reference


@pytest.mark.subprocess
@pytest.mark.slow
def test_check_json_feasible_tracking_design_is_rate_only():
    """feasible_scalar: printed and rigorous κ > 0, variant tracking: −z¹ᵀẏ^d is bounded (docs/check.md §4c), but no
    invariant region holds the initial states (the filter term of M; tests/verify/test_region.py): rate-only, exit 1."""
    p = run("check", str(DESIGNS / "feasible_scalar.toml"), "--json")
    j = json.loads(p.stdout)
    assert p.returncode == 1 and j["verdict"] == "rate-only" and not j["certified"], p.stderr
    assert j["feasible"] is True and j["feasible_rigorous"] is True and j["design"] == "feasible-scalar"
    assert j["binding"]["term"] == "observer" and j["unbounded_terms"] == []
    assert j["region"]["certified"] is False and "filter" in j["region"]["reason"]
    p = run("check", str(DESIGNS / "feasible_scalar.toml"), "--printed")
    assert p.returncode == 0, p.stderr


@pytest.mark.subprocess
@pytest.mark.parametrize(
    "content, fragment",
    [
        (b"name = [\n", "not valid TOML"),
        (b"name = \"x\"\nsystm = 1\n", "unknown key 'systm'"),
        (b"\xff\xfe bad", "not UTF-8"),
    ],
)
@pytest.mark.slow
def test_bad_input_is_one_line_exit_2(tmp_path, content, fragment):
    f = tmp_path / "bad.toml"
    f.write_bytes(content)
    p = run("check", str(f))
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in p.stderr
    assert lines[0].startswith("error: ") and str(f) in lines[0]


@pytest.mark.subprocess
@pytest.mark.slow
def test_missing_file_and_directory_exit_2(tmp_path):
    for target, fragment in ((tmp_path / "nope.toml", "no such file"), (tmp_path, "is a directory")):
        p = run("check", str(target))
        assert p.returncode == 2 and fragment in p.stderr and len(p.stderr.strip().splitlines()) == 1


@pytest.mark.subprocess
def test_usage_error_exit_2():
    p = run("check", "--no-such-flag")
    assert p.returncode == 2


@pytest.mark.subprocess
def test_help_lists_commands():
    p = run("--help")
    assert p.returncode == 0 and "check" in p.stdout


@pytest.mark.subprocess
def test_check_poles_of_a_linear_loop_equal_a_finite_difference_jacobian():
    """`check --poles T` (issue 31): region_scalar's laws are linear, so the closed loop's Jacobian is the same at
    every state; the reference is numpy's eigenvalues of a central-difference Jacobian of the loop's right-hand side
    at its initial state (an independent computation: no simulation, no AD)."""
    import numpy as np

    from mascot.design.loader import load_design
    from mascot.symbolic.closed_loop import build_closed_loop

    path = DESIGNS / "region_scalar.toml"
    p = run("check", str(path), "--json", "--poles", "2")
    poles = json.loads(p.stdout)["poles"]
    loop = build_closed_loop(load_design(path))
    w0, n, h = np.asarray(loop.w0, dtype=float), loop.size, 1e-6
    J = np.column_stack([(np.array(loop.rhs(0.0, w0 + h * e)).ravel() - np.array(loop.rhs(0.0, w0 - h * e)).ravel())
                         / (2 * h) for e in np.eye(n)])
    ref = np.sort(np.linalg.eigvals(J).real)
    got = np.sort([re for re, _ in poles["values"]])
    assert poles["at"] == 2.0 and poles["count"] == n == 8 and poles["unstable"] == 0
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6)
    assert run("check", str(path), "--poles", "-1").returncode == 2
