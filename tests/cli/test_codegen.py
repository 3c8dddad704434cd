"""Tests of ``mascot codegen`` and ``mascot simulate --backend c`` (in-process via main()).

Exit codes: 0 ok, 1 a validation figure above its tolerance, 2 bad input. The C backend's
trajectories are compared with the Python backend's files written by the same command.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest


from mascot.deploy.validation import deviation
from mascot.simulate.trajectory import load_npz
from _cli import run_main


needs_cc = pytest.mark.build




def _run(capsys, *args: str) -> tuple[int, str, str]:
    return run_main(capsys, *args)


@pytest.mark.slow
def test_codegen_writes_and_refuses_to_overwrite(capsys, tmp_path) -> None:
    out = tmp_path / "gen"
    code, stdout, err = _run(capsys, "codegen", "-o", str(out), "--json")
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["built"] is False and len(doc["controllers"]) == 3
    assert {"mascot_agent.h", "mascot_agent.c", "mascot_ctrl1.c", "mascot_model.c", "mascot_network.h",
            "mascot_sim.c", "main.c", "Makefile", "CMakeLists.txt", "mascot_codegen.json"} <= set(doc["files"])
    code, _, err = _run(capsys, "codegen", "-o", str(out))
    assert code == 2 and "not empty" in err and "--force" in err
    code, _, err = _run(capsys, "codegen", "-o", str(out), "--force")
    assert code == 0, err
    code, _, err = _run(capsys, "codegen")
    assert code == 2  # -o is required


@pytest.mark.subprocess
@pytest.mark.slow
@needs_cc
def test_codegen_build_prints_both_figures(capsys, tmp_path) -> None:
    out = tmp_path / "gen"
    code, stdout, err = _run(capsys, "codegen", "-o", str(out), "--build")
    assert code == 0, stdout + err
    text = " ".join(stdout.split())
    assert "on 1000 random inputs per controller" in text and "within the tolerance 1e-12" in text
    assert "a 1 s horizon (the default validation horizon; the design's is 20 s" in text
    assert "max relative deviation" in text and "within the tolerance 1e-09" in text
    assert (out / "libmascot_agent.a").exists() and (out / "mascot_sim").exists()
    p = subprocess.run(["./mascot_example"], cwd=out, capture_output=True, text=True)  # built by plain make
    assert p.returncode == 0 and "ok: all outputs finite" in p.stdout
    if shutil.which("cmake"):  # the CMake build gives the same programs
        b = out / "build-cmake"
        subprocess.run(["cmake", "-S", str(out), "-B", str(b)], check=True, capture_output=True)
        subprocess.run(["cmake", "--build", str(b), "-j2"], check=True, capture_output=True)
        q = subprocess.run([str(b / "mascot_example")], capture_output=True, text=True)
        assert q.returncode == 0 and q.stdout == p.stdout


@pytest.mark.slow
@needs_cc
def test_simulate_backend_c_matches_python(capsys, tmp_path) -> None:
    runs = {}
    for backend in ("python", "c"):
        out = tmp_path / backend
        code, stdout, err = _run(capsys, "simulate", "--t-final", "0.1", "--no-observer", "--no-lyapunov",
                                 "--backend", backend, "--json", "--out", str(out))
        assert code == 0, err
        runs[backend] = (json.loads(stdout), *load_npz(out / "trajectory.npz"))
    (sp, rp, mp), (sc, rc, mc) = runs["python"], runs["c"]
    assert sc["backend"] == "c" and mc["backend"] == "c" and mp["backend"] == "python"
    assert rc.w.shape == rp.w.shape and rc.steps == rp.steps == 1000
    assert deviation(rc.w, rp.w) <= 1e-9
    for key in ("tracking_error_final", "consensus_error_final", "peak_input"):
        assert np.allclose(sc["metrics"][key], sp["metrics"][key], rtol=1e-9)
    assert mc["layout"] == mp["layout"]


def test_simulate_backend_errors(capsys, tmp_path) -> None:
    code, _, err = _run(capsys, "simulate", "--backend", "fortran", "--out", str(tmp_path / "a"))
    assert code == 2 and "--backend" in err
    code, _, err = _run(capsys, "simulate", "--backend", "c", "--method", "bdf", "--out", str(tmp_path / "b"))
    assert code == 2 and "rk4, rk45" in err


@pytest.mark.slow
@needs_cc
def test_report_section_has_the_figures() -> None:
    from mascot.reports.codegen_section import report_section
    from mascot.design.loader import load_design
    from mascot.simulate.backends import BACKENDS

    assert "c" in BACKENDS
    sec = report_section(load_design(None))
    assert "1000 random inputs" in sec["text"] and "max relative deviation" in sec["text"]
    assert sec["controller_max"] <= 1e-12 and sec["simulation_max"] <= 1e-9
