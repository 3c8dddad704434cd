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
