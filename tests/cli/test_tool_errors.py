"""A failed external program is a tool error (exit 5) that names it, not a solver error (issue 25)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_failing_compiler_is_a_tool_error_naming_make_and_its_last_line(tmp_path) -> None:
    env = {**os.environ, "CC": "false"}  # a "compiler" on PATH that fails every call
    r = subprocess.run([sys.executable, "-m", "mascot", "codegen", "--build", "-o", str(tmp_path / "g")], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 5, (r.returncode, r.stderr)
    line = r.stderr.strip()
    assert line.count("\n") == 0 and line.startswith("tool error: make all shared failed (exit 2) in "), line
    where = str((tmp_path / "g").resolve())
    assert f" in {where}: make: *** [Makefile:" in line and line.endswith("Error 1"), line  # make's last line
    assert "solver" not in line


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_c_backend_without_a_compiler_is_refused_before_any_work(tmp_path) -> None:
    empty = tmp_path / "bin"
    empty.mkdir()
    env = {**os.environ, "PATH": str(empty), "CC": ""}  # no cc, gcc, clang or make to be found
    for args in (["simulate", "--backend", "c", "--out", str(tmp_path / "o")],
                 ["report", "--backend", "c", "-o", str(tmp_path / "r.pdf")]):
        r = subprocess.run([sys.executable, "-m", "mascot", *args], env=env, capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 2, (args, r.returncode, r.stderr)
        assert r.stderr.startswith("error: --backend: the c backend compiles a simulator") and \
            r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "r.pdf").exists()
