"""Tests of mascot.codegen's generated controller: files, names, header, build, and C against CasADi.

The references are the CasADi Functions the code is generated from (evaluated by
CasADi's own virtual machine) and, for the graph, the design's adjacency matrix read
directly. The paper example and tests/data/designs/chain3_expressions.toml (n = 3,
m = 2, r = 3) are generated and compiled once per module with `make`.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import threading

import numpy as np
import pytest

from mascot.codegen import naming
from mascot.codegen.toolchain import have_compiler, make
from mascot.simulate.compiled.project import generate_project
from mascot.deploy.validation import CONTROLLER_TOL, _Lib, validate_controllers
from mascot.kernel.errors import DesignError, UsageError
from mascot.design.loader import default_design_text, load_design, loads_design
from _paths import DESIGNS

needs_cc = pytest.mark.build


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The paper example and chain3, generated and built (all + shared)."""
    if not have_compiler():
        pytest.skip("no C compiler / make")
    out = {}
    for key, path in (("paper", None), ("chain3", DESIGNS / "chain3_expressions.toml")):
        d = load_design(path)
        gen = generate_project(d, tmp_path_factory.mktemp(key) / "gen")
        make(gen.out_dir, ("all", "shared"))
        out[key] = (d, gen)
    return out


def test_c_identifier_sanitises_everything() -> None:
    cases = {"jin2023-uav-attitude": "jin2023_uav_attitude", "../../etc/passwd": "etc_passwd",
             "a*/ b;\n#define x": "a_b_define_x", "": "design", "___": "design", "Ωmega 2": "mega_2",
             "x" * 80: "x" * 32}
    for text, expected in cases.items():
        assert naming.c_identifier(text) == expected
        assert re.fullmatch(r"[A-Za-z0-9_]+", naming.prefix(text)) and "__" not in naming.prefix(text)
    assert naming.prefix("9lives").startswith("mascot_9lives")


@pytest.mark.subprocess
def test_hostile_design_name_stays_out_of_paths_and_code(tmp_path) -> None:
    text = default_design_text().replace('name = "jin2023-uav-attitude"', 'name = "../x */ evil #define y"', 1)
    with pytest.raises(DesignError, match="name: must be printable"):  # a newline never reaches the C code
        loads_design(text.replace("evil #define", "evil\\n#define"))
    d = loads_design(text)
    gen = generate_project(d, tmp_path / "gen")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"]  # nothing written beside the folder
    assert all("/" not in f and "evil" not in f for f in gen.files)
    assert gen.spec.prefix == "mascot_x_evil_define_y"
    for f in gen.files:  # C, make and CMake text (the JSON manifest keeps the name, escaped)
        if f.endswith(".json"):
            continue
        body = (gen.out_dir / f).read_text()
        assert "*/ evil" not in body and "#define y" not in body
    idents = set(re.findall(r"\bmascot_\w+", (gen.out_dir / "mascot_agent.h").read_text()))
    assert idents and all(re.fullmatch(r"mascot_[A-Za-z0-9_]+", i) for i in idents)
    if have_compiler():  # the header and wrappers are valid C
        p = subprocess.run(["cc", "-std=c99", "-fsyntax-only", "mascot_agent.c"], cwd=gen.out_dir,
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr


def test_never_overwrites_without_force(tmp_path) -> None:
    d = load_design(None)
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(UsageError, match="not empty"):
        generate_project(d, tmp_path)
    (tmp_path / "file").write_text("x")
    with pytest.raises(UsageError, match="not a directory"):
        generate_project(d, tmp_path / "file", force=True)
    gen = generate_project(d, tmp_path, force=True)
    assert (tmp_path / "keep.txt").read_text() == "mine" and (tmp_path / "Makefile").exists()
    assert len(gen.spec.controllers) == 3  # agents 2 and 4 (one neighbour, weight 1, not pinned) share one


@pytest.mark.slow
def test_graph_tables_match_the_adjacency(built) -> None:
    for d, gen in built.values():
        A = np.asarray(d.graph.adjacency, dtype=float)
        spec = gen.spec
        for i in range(spec.N):
            expected = [j for j in range(spec.N) if A[i, j] > 0 and j != i]
            assert list(spec.col[spec.row_ptr[i]:spec.row_ptr[i + 1]]) == expected
        assert spec.edges == int(np.count_nonzero(A - np.diag(np.diag(A))))
        hdr = (gen.out_dir / "mascot_network.h").read_text()
        assert f"#define MASCOT_NET_EDGES {spec.edges}" in hdr and f"#define MASCOT_NET_NW {spec.size}" in hdr


def test_header_documents_ports_layout_and_work_sizes(built) -> None:
    d, gen = built["chain3"]
    h = (gen.out_dir / naming.AGENT_HEADER).read_text()
    for cs in gen.spec.controllers:
        M = cs.name.upper()
        assert f"controller {cs.index}: agents" in h and f"#define {M}_NXI {cs.nxi}" in h
        for port in ("x   [6]", "xn  [", "xi  [", "u   [3]", "dxi ["):
            assert port in h
        assert f"{cs.name}_update(" in h and f"{M}_SZ_W" in h
    assert "eta^2 = [eta^21; eta^22; eta^23]" in h and "W^1 = [W^1_1; W^1_2]" in h and "alpha_bar^2" in h
    assert "y_2 (a_ij = 2)" in h and "y_3 (a_ij = 0.5)" in h  # agent 1's weighted neighbours, in order
    assert "RK4" in h and "h < 2.785" in h and "no allocation, no global written, no I/O" in h
    # the documented sizes are the generated SZ_* macros
    for name, sz in gen.sizes.items():
        ctrl_h = next(p for p in gen.out_dir.glob("*.h") if f"#define {name}_SZ_W " in p.read_text())
        assert f"#define {name}_SZ_W {sz.w}\n" in ctrl_h.read_text()


@pytest.mark.subprocess
def test_library_allocates_nothing_and_writes_no_globals(built) -> None:
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    allowed = {"exp", "sin", "cos", "tan", "sqrt", "pow", "log", "tanh", "fabs", "fmax", "fmin", "atan", "atan2",
               "asin", "acos", "sinh", "cosh", "exp2", "log10", "floor", "ceil", "erf", "memcpy", "memset",
               "memmove"}
    for d, gen in built.values():
        objs = sorted(str(p) for p in (gen.out_dir / "build" / "lib").glob("*.o") if p.name != "main.o")
        out = subprocess.run(["nm", *objs], capture_output=True, text=True, check=True).stdout
        kinds = [line.split()[-2] for line in out.splitlines() if len(line.split()) >= 2]
        assert not set(kinds) & {"b", "B", "C"}, out  # no bss
        # writable data: only the agents table (function pointers: .data.rel.ro under -fPIC, read-only after
        # relocation), never a variable
        data = {ln.split()[-1] for ln in out.splitlines() if len(ln.split()) == 3 and ln.split()[1] in "dD"}
        assert data <= {f"{gen.spec.prefix}_agents"}, out
        table = subprocess.run(["objdump", "-t", str(gen.out_dir / "build" / "lib" / "mascot_agent.o")],
                               capture_output=True, text=True, check=True).stdout
        assert all(".data.rel.ro" in ln for ln in table.splitlines() if ln.endswith(f" {gen.spec.prefix}_agents"))
        undefined = {ln.split()[-1] for ln in out.splitlines() if ln.strip().startswith("U ")}
        assert {u for u in undefined if not u.startswith(gen.spec.prefix)} <= allowed, undefined


@pytest.mark.parametrize("key", ["paper", "chain3"])
def test_compiled_controller_equals_casadi(built, key) -> None:
    d, gen = built[key]
    r = validate_controllers(gen.out_dir, gen.spec, "double", 1000, d.simulation.step)
    assert r["passed"] and r["max"] <= CONTROLLER_TOL, r
    assert len(r["controllers"]) == len(gen.spec.controllers) and r["samples"] == 1000


@pytest.mark.subprocess
def test_example_runs_and_embedded_int_build_compiles(built) -> None:
    d, gen = built["chain3"]
    p = subprocess.run(["./mascot_example"], cwd=gen.out_dir, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "ok: all outputs finite" in p.stdout, p.stdout + p.stderr
    assert p.stdout.count("u(end)") == len(gen.spec.controllers)
    for src in ("mascot_ctrl1.c", "mascot_agent.c"):  # an embedded build with casadi_int = int
        q = subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-Dcasadi_int=int", "-fsyntax-only", src],
                           cwd=gen.out_dir, capture_output=True, text=True)
        assert q.returncode == 0, q.stderr


def test_concurrent_calls_with_own_work_memory(built) -> None:
    d, gen = built["paper"]
    cs = gen.spec.controllers[0]
    lib = _Lib(gen.out_dir / "libmascot_agent.so", "double")
    ev = lib.fn(cs.name + "_eval", 6)
    rng = np.random.default_rng(3)
    inputs = [rng.normal(size=n) for n in (6, 6, 3, cs.nxi)]
    ref_u, ref_d = (np.asarray(o).ravel() for o in cs.controller.function(*inputs))
    import ctypes

    failures = []

    def worker() -> None:
        ptrs = [lib.arr(v) for v in inputs]
        u, up = lib.arr(np.zeros(3))
        dx, dp = lib.arr(np.zeros(cs.nxi))
        iw = (ctypes.c_longlong * 8)()
        w, wp = lib.arr(np.zeros(256))
        for _ in range(2000):
            ev(*(p for _, p in ptrs), up, dp, iw, wp)
            if not (np.array_equal(u, ref_u) and np.array_equal(dx, ref_d)):
                failures.append(1)
                return

    threads = [threading.Thread(target=worker) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not failures


@pytest.mark.slow
@needs_cc
def test_float_build_reports_its_error(tmp_path) -> None:
    d = load_design(None)
    gen = generate_project(d, tmp_path / "f", real="float")
    assert "#define casadi_real float" in (gen.out_dir / "mascot_ctrl1.h").read_text()
    assert "#define casadi_real double" in (gen.out_dir / "mascot_model.h").read_text()  # simulator: double
    make(gen.out_dir, ("shared",))
    r = validate_controllers(gen.out_dir, gen.spec, "float", 200, d.simulation.step)
    # float rounding, ~2^-24 relative; since issue 17 the float build has its own tolerance (128 float eps)
    assert r["passed"] is True and r["tolerance"] == 128 * 2.0 ** -23 and 1e-9 < r["max"] < 1e-5, r
