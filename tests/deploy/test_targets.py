"""Tests of the embedded side of mascot.codegen (issue 17): strict C99 for both precisions, true single
precision, the agents table, and the Cortex-M test images in QEMU against the host build."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from mascot.codegen.toolchain import compiler
from mascot.simulate.compiled.project import generate_project
from mascot.design.loader import load_design

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wdouble-promotion", "-Wconversion", "-Werror"]
needs_cc = pytest.mark.build


@pytest.fixture(scope="module")
def paper():
    return load_design()


@pytest.fixture(scope="module", params=["double", "float"])
def project(request, paper, tmp_path_factory):
    return generate_project(paper, tmp_path_factory.mktemp(request.param) / "p", real=request.param)


def _cc(args, cwd):
    p = subprocess.run([*compiler().split(), *args], cwd=cwd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


@pytest.mark.subprocess
@pytest.mark.slow
@needs_cc
def test_generated_sources_compile_with_the_strict_warning_set(project) -> None:
    d = project.out_dir
    lib = sorted(p.name for p in d.glob("*.c") if p.name not in ("mascot_sim.c", "mascot_model.c"))
    for src in lib:  # the controller library and the example, in the project's precision
        _cc([*STRICT, "-c", src, "-o", f"{src}.o"], d)
    for src in ("mascot_sim.c", "mascot_model.c", "mascot_agent.c", "mascot_ctrl1.c"):  # the simulator: double
        _cc([*STRICT, "-Dcasadi_real=double", "-DMASCOT_REAL_DOUBLE", "-c", src, "-o", f"{src}.sim.o"], d)


def test_generated_text_is_ascii_and_float_means_float(project) -> None:
    for p in project.out_dir.iterdir():
        if p.is_file() and p.suffix in (".c", ".h", ".txt", ".json", "") :
            assert all(b < 128 for b in p.read_bytes()), p.name
    code = re.sub(r"/\*.*?\*/", " ", (project.out_dir / "mascot_ctrl1.c").read_text(), flags=re.S)
    if project.real == "float":
        assert re.search(r"(?<![\w(])exp\(", code) is None and "MASCOT_M(exp)(" in code
        assert re.search(r"(?<![\w.(])\d+\.\d*(e[+-]?\d+)?(?![\w.)])", code) is None  # every literal wrapped
        assert "#define MASCOT_F(x) x##f" in code
    else:
        assert "MASCOT_F" not in code and "exp(" in code


@pytest.mark.subprocess
@needs_cc
def test_float_objects_call_only_float_libm(paper, tmp_path) -> None:
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    gen = generate_project(paper, tmp_path / "f", real="float")
    _cc([*STRICT, "-O2", "-c", "mascot_ctrl1.c", "-o", "c1.o"], gen.out_dir)
    out = subprocess.run(["nm", "-u", "c1.o"], cwd=gen.out_dir, capture_output=True, text=True, check=True).stdout
    undefined = {ln.split()[-1] for ln in out.splitlines() if ln.strip()}
    assert "expf" in undefined and "exp" not in undefined, undefined


@pytest.mark.subprocess
@pytest.mark.slow
@needs_cc
def test_agents_table_matches_the_design(paper, tmp_path) -> None:
    gen = generate_project(paper, tmp_path / "p")
    p = gen.spec.prefix
    (gen.out_dir / "table.c").write_text(f"""#include <stdio.h>
#include "mascot_agent.h"
int main(void) {{
  int i, k;
  for (i = 0; i < {p.upper()}_N_AGENTS; ++i) {{
    const {p}_agent_t* a = &{p}_agents[i];
    printf("%d %d %d %.17g %d", a->agent, a->controller, a->pinned, a->pinning, a->n_neighbours);
    for (k = 0; k < a->n_neighbours; ++k) printf(" %d:%.17g", a->neighbours[k], a->weights[k]);
    printf(" | %d\\n", a->update == {p}_ctrl2_update);
  }}
  return 0;
}}
""")
    srcs = ["table.c", "mascot_agent.c", *(f"mascot_ctrl{c.index}.c" for c in gen.spec.controllers)]
    _cc([*STRICT, "-o", "table", *srcs, "-lm"], gen.out_dir)
    lines = subprocess.run(["./table"], cwd=gen.out_dir, capture_output=True, text=True, check=True).stdout.split("\n")
    A, h = np.asarray(paper.graph.adjacency, float), np.asarray(paper.graph.pinning, float).ravel()
    assert len([ln for ln in lines if ln]) == len(paper.agents) == 4
    for i in range(4):
        head, ctrl2 = lines[i].split(" | ")
        agent, c, pinned, hi, deg, *nb = head.split()
        assert int(agent) == i + 1 and int(c) == gen.spec.agent_ctrl[i]
        assert int(pinned) == int(h[i] > 0) and float(hi) == h[i]
        expect = [(j + 1, A[i, j]) for j in range(4) if A[i, j] > 0]
        assert int(deg) == len(expect) and [(int(a), float(b)) for a, b in (x.split(":") for x in nb)] == expect
        assert int(ctrl2) == int(gen.spec.agent_ctrl[i] == 2)  # agents 2 and 4 share controller 2
    assert [gen.spec.agent_ctrl[i] for i in range(4)] == [1, 2, 3, 2]


@pytest.mark.slow
@pytest.mark.build
@pytest.mark.qemu  # apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
@pytest.mark.parametrize("target,real", [("cortex-m4f", "float"), ("cortex-m3", "double")])
def test_target_image_in_qemu_equals_the_host_build(paper, tmp_path, target, real) -> None:
    from mascot.deploy.targets.qemu_run import TARGET_TOL, run_target
    from mascot.deploy.targets.boards import TARGETS
    from mascot.deploy.targets.image import write_target

    gen = generate_project(paper, tmp_path / "p", real=real)
    write_target(gen, TARGETS[target])
    r = run_target(gen, TARGETS[target])
    eps = float(np.finfo(np.float32 if real == "float" else np.float64).eps)
    assert r["tolerance"] == TARGET_TOL[real] == 64 * eps
    assert len(r["controllers"]) == 3 and r["passed"], r
    for row in r["controllers"]:
        assert row["steps"] == 100
        assert row["target_vs_host"] <= 64 * eps  # measured: at most 1 ulp-level differences (libm)
        # against the double CasADi Function: float rounding (~2^-24), or double rounding
        assert row["vs_casadi"] <= (128 * eps if real == "float" else 1e-12)
        assert row["flash"] > 1000 and row["static_ram"] == 0
        assert 0 < row["stack_measured"] < 4096 and row["stack_static"] > 0
        assert row["instructions"] is None or row["instructions"] > 100
        if target == "cortex-m4f":
            assert row["double_helpers"] == []  # single-precision FPU: no software double
        else:
            assert "__aeabi_dmul" in row["double_helpers"]  # the check does see software double
    assert r["calibration_ticks"] in (None, 0) or r["instructions_counted"]


@pytest.mark.slow
@pytest.mark.build
@pytest.mark.qemu
@pytest.mark.subprocess
def test_target_build_with_a_relative_out_folder(tmp_path) -> None:
    # issue 25: "-o gen_m4" failed with "make: *** gen_m4/target: No such file or directory" (make -C a relative
    # path from inside that very folder); absolute folders are the test above
    import sys

    r = subprocess.run([sys.executable, "-m", "mascot", "codegen", "--target", "cortex-m3", "--build", "-o", "gen_m4",
                        "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-800:]
    import json

    summary = json.loads(r.stdout)
    assert summary["target"]["built"] and summary["target"]["passed"]
    assert (tmp_path / "gen_m4" / "target" / "image.elf").is_file()

