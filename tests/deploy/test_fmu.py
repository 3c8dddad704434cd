"""Tests of the FMI 2.0 co-simulation FMUs (mascot.deploy.fmu.writer, .fmu_spec, .fmu_xml, .fmu_check).

The client is FMPy (PyPI ``fmpy``, in the ``[test]`` extra), used as an importer would:
``fmpy.validate_fmu`` (schema, names, variables, model structure), ``fmpy.simulate_fmu``
and its low-level ``fmpy.fmi2.FMU2Slave``. References never come from the FMUs:

* the closed-loop FMU against the compiled simulator (:func:`mascot.simulate.compiled.backend.simulate_c`,
  what ``mascot simulate --backend c`` runs) and the CasADi RK4 backend
  (:func:`mascot.simulate.simulation.simulate`), same design, step and grid;
* the controller FMUs, driven in a loop with this file's own plant integration (RK4 of
  the CasADi plant Functions (1) with u held over the communication step), against the
  same sampled-data loop with the CasADi controller Functions (the law and the discrete
  update of :mod:`mascot.codegen.discrete_update`) in place of the FMUs; and, as an order-of-
  accuracy check, against the continuous closed loop of the compiled simulator, which a
  sample-and-hold loop approaches at first order in the communication step.

Designs: the paper example (embedded default) through ``mascot codegen --fmu --build``,
and ``tests/data/designs/chain3_expressions.toml`` (n = 3, m = 2, s = 3, two pinned agents,
weights 2 and 0.5, HODO of order 3 on two subsystems, no units) through the library; the
design with ``[[faults]]`` is refused.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from mascot.codegen.toolchain import make
from mascot.deploy.validation import SIMULATION_TOL, deviation


fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu  # noqa: E402
from _paths import DESIGNS, ROOT

CHAIN3 = ROOT / "tests" / "data" / "designs" / "chain3_expressions.toml"
pytestmark = [pytest.mark.build, pytest.mark.fmu, pytest.mark.slow]  # the module's FMUs take about 13 s to build




def _cli(capsys, *args: str) -> tuple[int, str, str]:
    from mascot.cli import main

    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


class Built:
    """A design, its generated project folder (with mascot_sim built) and its FMU archives by kind/agent."""

    def __init__(self, design, out: Path, fmus: list[dict], unpacked: Path, summary: dict | None = None):
        from mascot.codegen.project_spec import network_spec

        self.design, self.out, self.summary = design, out, summary
        self.spec = network_spec(design)
        self.files = {("closed_loop" if e["kind"] == "closed_loop" else e["agent"]): out / e["file"] for e in fmus}
        self.entries = fmus
        self.dirs = {}
        for key, path in self.files.items():  # unpacked once, as an importer does
            d = unpacked / path.stem
            with zipfile.ZipFile(path) as zf:
                zf.extractall(d)
            self.dirs[key] = d

    def slave(self, key, name: str = "inst", callbacks=None) -> tuple[FMU2Slave, dict]:
        md = fmpy.read_model_description(str(self.dirs[key]))
        s = FMU2Slave(guid=md.guid, unzipDirectory=str(self.dirs[key]), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        s.instantiate(callbacks=callbacks)
        return s, {v.name: v.valueReference for v in md.modelVariables}


@pytest.fixture(scope="module")
def paper(tmp_path_factory) -> Built:
    """The paper example through the command line: codegen --fmu --build --json (the in-tool check included)."""
    from mascot.cli import main
    from mascot.design.loader import load_design

    out = tmp_path_factory.mktemp("paper") / "gen"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as exc:
        main(["codegen", "-o", str(out), "--fmu", "--build", "--json"])
    assert int(exc.value.code or 0) == 0, buf.getvalue()[-2000:]
    summary = json.loads(buf.getvalue())
    return Built(load_design(None), out, summary["fmu"]["fmus"], tmp_path_factory.mktemp("paper-unpacked"), summary)


@pytest.fixture(scope="module")
def chain3(tmp_path_factory) -> Built:
    """chain3_expressions through the library: generate, write, build and zip the FMUs; make mascot_sim."""
    from mascot.deploy.fmu.writer import build_fmus, write_fmus
    from mascot.simulate.compiled.project import generate_project
    from mascot.design.loader import load_design

    d = load_design(CHAIN3)
    out = tmp_path_factory.mktemp("chain3") / "gen"
    gen = generate_project(d, out)
    fmu = build_fmus(out, write_fmus(gen, d))
    make(out, ("mascot_sim",))
    return Built(d, out, fmu["fmus"], tmp_path_factory.mktemp("chain3-unpacked"))


# --------------------------------------------------------------------------------------------
# The archives and their model descriptions


@pytest.mark.subprocess
@pytest.mark.slow
def test_cli_writes_builds_and_checks_every_fmu(paper) -> None:
    s = paper.summary
    fmus = s["fmu"]["fmus"]
    assert [e["file"] for e in fmus] == ["jin2023_uav_attitude_closed_loop.fmu"] + [
        f"jin2023_uav_attitude_controller_{i}.fmu" for i in range(1, 5)]
    assert all(e["built"] and Path(e["path"]).is_file() for e in fmus) and s["fmu"]["skipped"] is None
    v = s["fmu"]["validation"]  # the in-tool check: FMPy's validation and the closed loop over the 1 s default
    assert v["passed"] and not any(v["problems"].values()) and v["closed_loop"]["samples"] == 1001
    assert v["closed_loop"]["max_rel_deviation"] <= SIMULATION_TOL
    headers = Path(fmpy.__file__).parent / "c-code"
    for e in fmus:
        ident = e["identifier"]
        assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident) and len(ident) <= 64
        with zipfile.ZipFile(e["path"]) as zf:
            names = zf.namelist()
            assert names == sorted(names) and "modelDescription.xml" in names
            assert f"binaries/linux64/{ident}.so" in names
            assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())
            for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):  # FMPy's, byte for byte
                assert zf.read(f"sources/{h}") == (headers / h).read_bytes()
            md = fmpy.read_model_description(e["path"])
            assert md.guid == e["guid"] and md.coSimulation.modelIdentifier == ident
            for f in md.buildConfigurations[0].sourceFileSets[0].sourceFiles:  # CoSimulation/SourceFiles
                assert f"sources/{f}" in names
        so = paper.out / "fmu" / ident / "binaries" / "linux64" / f"{ident}.so"
        exported = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout
        symbols = {line.split()[-1] for line in exported.splitlines() if line.strip()}
        assert symbols and all(x.startswith("fmi2") for x in symbols), sorted(symbols)[:5]


@pytest.mark.slow
@pytest.mark.parametrize("which", ["paper", "chain3"])
def test_fmpy_validate_fmu_reports_no_problem(request, which) -> None:
    b = request.getfixturevalue(which)
    assert len(b.files) == 1 + b.spec.N
    for key, path in b.files.items():
        assert validate_fmu(str(path)) == [], (key, path)


def test_model_descriptions_cite_the_paper_and_carry_units(paper, chain3) -> None:
    md = fmpy.read_model_description(str(paper.files["closed_loop"]))
    var = {v.name: v for v in md.modelVariables}
    assert var["z1[2,3]"].causality == "output" and "(16)" in var["z1[2,3]"].description
    assert var["u[1,1]"].unit == "N" and var["y[4,1]"].unit == "rad" and var["x[1,2,1]"].unit == "rad/s"
    assert var["step"].variability == "fixed" and float(var["step"].start) == paper.design.simulation.step
    assert var["method"].type == "Enumeration" and int(var["method"].start) == 1
    assert float(var["x0[4,1,2]"].start) == 15.0 and md.defaultExperiment.stopTime == "20.0"
    c1 = fmpy.read_model_description(str(paper.files[1]))
    names = [v.name for v in c1.modelVariables if v.causality == "input"]
    assert names == [f"x[{q},{l}]" for q in (1, 2) for l in (1, 2, 3)] + [
        f"y_{j}[{l}]" for j in (2, 3) for l in (1, 2, 3)] + [f"yd[{l}]" for l in (1, 2, 3)]
    locals_ = [v for v in c1.modelVariables if v.causality == "local"]
    assert len(locals_) == 30 and locals_[0].name == "eta_2[1,1]" and "(9)-(12)" in locals_[0].description
    assert any(v.name == "W_2[3,7]" and "(64)" in v.description for v in locals_)
    assert any(v.name == "alpha_bar_1[2]" and "(19)" in v.description for v in locals_)
    for out in c1.outputs:  # u_1 depends on inputs only, the structure CasADi's Jacobian has
        assert out.dependencies and all(d.causality == "input" for d in out.dependencies)
    c4 = fmpy.read_model_description(str(paper.files[4]))
    assert [v.name for v in c4.modelVariables if v.causality == "input"][-3:] == ["y_3[1]", "y_3[2]", "y_3[3]"]
    ch = fmpy.read_model_description(str(chain3.files[3]))  # agent 3: pinned (h = 0.5), neighbours 1 and 2
    assert {v.unit for v in ch.modelVariables} == {None}
    desc = {v.name: v.description for v in ch.modelVariables}
    assert "a_31 = 0.5" in desc["y_1[1]"] and "h_3 = 0.5" in desc["yd[2]"] and "u[3]" in desc


def test_zip_is_deterministic_and_guid_follows_the_code(paper, tmp_path) -> None:
    from mascot.deploy.fmu.writer import zip_fmu

    e = paper.entries[1]
    a = zip_fmu(Path(e["folder"]), tmp_path / "a.fmu").read_bytes()
    b = zip_fmu(Path(e["folder"]), tmp_path / "b.fmu").read_bytes()
    assert a == b == Path(e["path"]).read_bytes()
    from types import SimpleNamespace

    from mascot.deploy.fmu.interface import closed_loop_fmu

    same = closed_loop_fmu(SimpleNamespace(manifest={"hash": paper.summary["hash"]}, spec=paper.spec), paper.design)
    other = closed_loop_fmu(SimpleNamespace(manifest={"hash": "0" * 64}, spec=paper.spec), paper.design)
    assert same.guid == paper.entries[0]["guid"] != other.guid  # the GUID follows the generated code's hash


def test_model_description_writer_refuses_inconsistent_variables() -> None:
    from mascot.deploy.fmu.model_description import Variable, model_description

    def md(variables):
        return model_description(model_name="m", identifier="m", guid="{g}", description="", generation_tool="t",
                                 version="1", variables=variables, source_files=["m.c"], experiment={"stopTime": 1.0})

    a = Variable("a", 0, "input", "continuous", "", start=0.0)
    text = md([a, Variable("b", 1, "output", "continuous", "", initial="calculated", depends=("a",))])
    assert '<Unknown index="2" dependencies="1" />' in text and text.startswith('<?xml version="1.0"')
    for bad, why in (([a, Variable("a", 1, "local", "continuous", "")], "used twice"),
                     ([a, Variable("c", 0, "local", "continuous", "")], "value reference 0 used twice"),
                     ([a, Variable("c", 1, "local", "continuous", "", unit="furlong")], "not defined"),
                     ([a, Variable("c", 1, "output", "continuous", "", depends=("x",))], "not an input"),
                     ([Variable("c", 1, "parameter", "fixed", "", start=float("nan"))], "finite")):
        with pytest.raises(ValueError, match=why):
            md(bad)


@pytest.mark.subprocess
def test_fmu_sources_compile_warning_free(paper, tmp_path) -> None:
    """The FMUs' own C (not CasADi's, checked elsewhere) under the strict warning set, as a source FMU importer."""
    from mascot.codegen.toolchain import compiler

    for e in paper.entries[:2]:
        src = Path(e["folder"]) / "sources"
        main = "fmu_closed_loop.c" if e["kind"] == "closed_loop" else "fmu_controller.c"
        p = subprocess.run([*compiler().split(), "-std=c99", "-O2", "-fPIC", "-ffp-contract=off", "-Wall", "-Wextra",
                            "-Wpedantic", "-Wdouble-promotion", "-Wconversion", "-Werror", f"-I{src}", "-c",
                            str(src / main), "-o", str(tmp_path / "strict.o")], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr[-3000:]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake (FMPy builds source FMUs with it)")
def test_fmpy_builds_the_source_fmu_to_the_same_results(paper, tmp_path) -> None:
    """The archive's sources/ are complete: FMPy's own build (CMake, its compiler flags) gives the same run."""
    from fmpy.build import build_platform_binary

    from mascot.deploy.fmu.check import closed_loop_names

    src = tmp_path / "source-only"
    with zipfile.ZipFile(paper.files["closed_loop"]) as zf:
        zf.extractall(src, [n for n in zf.namelist() if not n.startswith("binaries/")])
    assert not (src / "binaries").exists()
    build_platform_binary(src, build_dir=_mkdir(tmp_path / "cmake"))
    names = closed_loop_names(paper.spec.N, paper.spec.m, paper.spec.s)
    _, theirs = _fmu_signals(src, names, 0.1, 1e-3)
    _, ours = _fmu_signals(paper.dirs["closed_loop"], names, 0.1, 1e-3)
    assert deviation(theirs, ours) <= 1e-12


def _mkdir(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


# --------------------------------------------------------------------------------------------
# The closed-loop FMU against the compiled simulator and the CasADi backend


def _fmu_signals(path: Path, names: list[str], T: float, dt: float, **start) -> tuple[np.ndarray, np.ndarray]:
    r = fmpy.simulate_fmu(str(path), stop_time=T, output_interval=dt, output=names, start_values=start)
    return r["time"], np.stack([r[n] for n in names], axis=1)


@pytest.mark.parametrize("which, T", [("paper", 0.5), ("chain3", 0.02)])
@pytest.mark.parametrize("method", ["rk4", "rk45"])
def test_closed_loop_fmu_reproduces_simulate_backend_c(request, which, T, method) -> None:
    from mascot.simulate.compiled.backend import simulate_c
    from mascot.deploy.fmu.check import closed_loop_names, stack_signals
    from mascot.simulate.output_grid import output_step_for

    b = request.getfixturevalue(which)
    h = b.design.simulation.step
    dt = output_step_for(T, h)
    ref = simulate_c(b.design, T, h, output_step=dt, method=method, project=b.out, loop=b.spec.loop)
    names = closed_loop_names(b.spec.N, b.spec.m, b.spec.s)
    t, got = _fmu_signals(b.files["closed_loop"], names, T, dt, method=1 if method == "rk4" else 2)
    assert not ref.diverged and got.shape == (len(ref.t), len(names)) and np.allclose(t, ref.t, rtol=0, atol=1e-12)
    assert deviation(got, stack_signals(ref)) <= 1e-9
    if method == "rk45":  # the method parameter switches the integrator: rk45 differs from rk4 beyond rounding
        rk4 = simulate_c(b.design, T, h, output_step=dt, project=b.out, loop=b.spec.loop)
        assert deviation(got, stack_signals(rk4)) > 1e-12


def test_closed_loop_fmu_reproduces_the_casadi_backend(paper) -> None:
    from mascot.deploy.fmu.check import closed_loop_names, stack_signals
    from mascot.simulate.simulation import simulate

    T, h = 0.2, paper.design.simulation.step
    ref = simulate(paper.spec.loop, T, h, output_step=1e-3)
    names = closed_loop_names(paper.spec.N, paper.spec.m, paper.spec.s)
    t, got = _fmu_signals(paper.files["closed_loop"], names, T, 1e-3)
    assert got.shape[0] == len(ref.t) and deviation(got, stack_signals(ref)) <= SIMULATION_TOL


def test_closed_loop_parameters_are_the_runtime_inputs(paper, tmp_path) -> None:
    """x0 and step set through FMPy's start values equal a design with that initial state, at that step."""
    from mascot.simulate.compiled.backend import simulate_c
    from mascot.deploy.fmu.check import closed_loop_names, stack_signals
    from mascot.design.loader import load_design

    text = paper.design.text.replace("initial_state = [5, 5, 5, 0, 0, 0]", "initial_state = [4, 5, 5, 0, 0, 0.5]")
    assert text != paper.design.text
    (tmp_path / "moved.toml").write_text(text)
    moved = load_design(tmp_path / "moved.toml")
    T, h = 0.1, 5e-5
    ref = simulate_c(moved, T, h, output_step=1e-3, project=paper.out)
    names = closed_loop_names(paper.spec.N, paper.spec.m, paper.spec.s)
    _, got = _fmu_signals(paper.files["closed_loop"], names, T, 1e-3, **{"x0[2,1,1]": 4.0, "x0[2,2,3]": 0.5},
                          step=h)
    assert deviation(got, stack_signals(ref)) <= 1e-9
    base = simulate_c(paper.design, T, paper.design.simulation.step, output_step=1e-3, project=paper.out)
    assert deviation(got, stack_signals(base)) > 1e-6  # the parameters did change the run


def test_closed_loop_divergence_is_an_error_at_the_simulators_sample(chain3) -> None:
    """chain3 leaves state_limit = 1e6 near 0.03 s: doStep returns fmi2Error there, with a message; no crash."""
    from mascot.simulate.compiled.backend import simulate_c

    ref = simulate_c(chain3.design, 0.1, 1e-4, output_step=1e-3, project=chain3.out, loop=chain3.spec.loop)
    assert ref.diverged
    log, cb = _logger()
    s, vr = chain3.slave("closed_loop", callbacks=cb)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t, failed = 0.0, None
    for k in range(100):
        try:
            s.doStep(t, 1e-3)
        except FMICallException as exc:
            failed = (k + 1) * 1e-3, exc.status
            break
        t = (k + 1) * 1e-3
    assert failed is not None and failed[1] == 3 and failed[0] == pytest.approx(ref.diverged_at)
    assert any("diverged" in m for _, _, m in log)
    y = s.getReal([vr["y[1,1]"]])  # values stay readable in the error state
    assert len(y) == 1
    with pytest.raises(FMICallException):
        s.doStep(t, 1e-3)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)  # usable again after fmi2Reset
    s.freeInstance()


# --------------------------------------------------------------------------------------------
# The controller FMUs in a loop with this file's plant


def _plant_step(b: Built, H: float) -> ca.Function:
    """One RK4 step of size H of every plant (1), u held: (t, X, U) -> X+ (CasADi plant Functions, design's p)."""
    from mascot.simulate.compiled.runtime_inputs import runtime_inputs
    from mascot.symbolic.plant import plant_function

    d, sp = b.design, b.spec
    nx, s = sp.n * sp.m, sp.s
    p = runtime_inputs(d).p
    t, X, U = ca.SX.sym("t"), ca.SX.sym("X", sp.N * nx), ca.SX.sym("U", sp.N * s)
    plants = [plant_function(d, a, runtime=True) for a in d.agents]

    def f(tt, XX):
        return ca.vertcat(*[plants[i](tt, XX[i * nx:(i + 1) * nx], U[i * s:(i + 1) * s], p[sp.p_off[i]:sp.p_off[i + 1]])
                            for i in range(sp.N)])

    k1 = f(t, X)
    k2 = f(t + H / 2, X + H / 2 * k1)
    k3 = f(t + H / 2, X + H / 2 * k2)
    k4 = f(t + H, X + H * k3)
    return ca.Function("test_plant_step", [t, X, U], [X + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def _measurements(b: Built, X: np.ndarray, t: float, leader) -> list[np.ndarray]:
    """Per agent, the controller's inputs [x_i; y_j (neighbours, increasing j); y^d (pinned)]."""
    sp, nx, m = b.spec, b.spec.n * b.spec.m, b.spec.m
    yd = np.asarray(leader(t), dtype=float).ravel()
    out = []
    for i in range(sp.N):
        parts = [X[i * nx:(i + 1) * nx]] + [X[j * nx:j * nx + m] for j in sp.col[sp.row_ptr[i]:sp.row_ptr[i + 1]]]
        if b.design.graph.pinning[i] > 0:
            parts.append(yd)
        out.append(np.concatenate(parts))
    return out


def _fmu_loop(b: Built, T: float, H: float) -> tuple[np.ndarray, np.ndarray]:
    """The controller FMUs (FMPy's FMU2Slave) in a Jacobi loop with the plants: states X_k and controls U_k."""
    from mascot.simulate.compiled.runtime_inputs import runtime_inputs
    from mascot.symbolic.closed_loop import leader_function

    sp, leader, plant = b.spec, leader_function(b.design), _plant_step(b, H)
    slaves = []
    for i in range(1, sp.N + 1):
        s, vr = b.slave(i, name=f"agent{i}")
        md = fmpy.read_model_description(str(b.dirs[i]))
        ins = [vr[v.name] for v in md.modelVariables if v.causality == "input"]
        outs = [vr[f"u[{l}]"] for l in range(1, sp.s + 1)]
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        slaves.append((s, ins, outs))
    X = runtime_inputs(b.design).x0.copy()
    Xs, Us = [X.copy()], []
    for k in range(round(T / H)):
        t = k * H
        for (s, ins, _), v in zip(slaves, _measurements(b, X, t, leader)):
            s.setReal(ins, list(v))  # x_i, y_j, y^d at t
        if k == 0:
            for s, _, _ in slaves:
                s.exitInitializationMode()  # xi_i(0) from the inputs at t = 0
        U = np.concatenate([s.getReal(outs) for s, _, outs in slaves])  # u_i at t, held over [t, t + H)
        for s, _, _ in slaves:
            s.doStep(t, H)
        X = np.asarray(plant(t, X, U), dtype=float).ravel()
        Xs.append(X.copy())
        Us.append(U)
    for s, _, _ in slaves:
        s.terminate()
        s.freeInstance()
    return np.array(Xs), np.array(Us)


def _casadi_loop(b: Built, T: float, H: float) -> tuple[np.ndarray, np.ndarray]:
    """The same loop with the CasADi controller Functions: u, xi+ = step(x, xn, yd, xi, H); xi(0) = init."""
    from mascot.simulate.compiled.runtime_inputs import runtime_inputs
    from mascot.codegen.discrete_update import update_expressions
    from mascot.symbolic.closed_loop import leader_function

    sp, leader, plant = b.spec, leader_function(b.design), _plant_step(b, H)
    ctrl = [sp.controllers[c - 1].controller for c in sp.agent_ctrl]
    steps = [ca.Function("test_step", *update_expressions(c.function)[:2]) for c in ctrl]
    sizes = [[c.function.size1_in(k) for k in range(c.function.n_in() - 1)] for c in ctrl]

    def split(v, sz):
        return np.split(v, np.cumsum(sz)[:-1])

    X = runtime_inputs(b.design).x0.copy()
    xi = [np.asarray(c.init(*split(v, sz)), dtype=float).ravel()
          for c, v, sz in zip(ctrl, _measurements(b, X, 0.0, leader), sizes)]
    Xs, Us = [X.copy()], []
    for k in range(round(T / H)):
        t, U = k * H, []
        for i, v in enumerate(_measurements(b, X, t, leader)):
            u, xi_next = steps[i](*split(v, sizes[i]), xi[i], H)
            U.append(np.asarray(u, dtype=float).ravel())
            xi[i] = np.asarray(xi_next, dtype=float).ravel()
        U = np.concatenate(U)
        X = np.asarray(plant(t, X, U), dtype=float).ravel()
        Xs.append(X.copy())
        Us.append(U)
    return np.array(Xs), np.array(Us)


@pytest.mark.slow
@pytest.mark.parametrize("which, T", [("paper", 0.2), ("chain3", 0.02)])
def test_controller_fmus_in_a_loop_reproduce_the_casadi_controllers(request, which, T) -> None:
    b = request.getfixturevalue(which)
    H = b.design.simulation.step
    X, U = _fmu_loop(b, T, H)
    Xr, Ur = _casadi_loop(b, T, H)
    assert np.all(np.isfinite(X)) and X.shape == Xr.shape
    assert deviation(X, Xr) <= 1e-9 and deviation(U, Ur) <= 1e-9


def test_controller_fmu_loop_approaches_the_continuous_closed_loop(paper) -> None:
    """The sampled-data loop differs from `mascot simulate --backend c` by O(H): halving H halves the deviation."""
    from mascot.simulate.compiled.backend import simulate_c

    T, h = 0.1, paper.design.simulation.step
    sp = paper.spec
    ref = simulate_c(paper.design, T, h, output_step=h, project=paper.out, loop=sp.loop)
    xs = np.concatenate([np.arange(o, o + sp.n * sp.m) for o in sp.x_off])
    devs = []
    for H in (h, h / 2):
        X, _ = _fmu_loop(paper, T, H)
        every = round(h / H)
        devs.append(deviation(X[::every], ref.w[:, xs]))
    assert devs[0] < 0.05 and 1.7 < devs[0] / devs[1] < 2.3, devs


# --------------------------------------------------------------------------------------------
# Invalid calls: fmi2Error with a logged message, never a crash


def _logger():
    """FMI callbacks whose logger records (status, category, message)."""
    from fmpy import calloc, free

    log: list[tuple[int, str, str]] = []

    def record(env, name, status, category, message):
        log.append((status, (category or b"").decode(), (message or b"").decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(record)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb._keep = record  # the Python function lives as long as the callbacks
    return log, cb


def _raises(log: list, call, *args, text: str) -> None:
    """``call(*args)`` returns fmi2Error (FMPy raises, status 3) and the FMU logged an error containing ``text``."""
    n = len(log)
    with pytest.raises(FMICallException) as exc:
        call(*args)
    assert exc.value.status == 3
    assert any(st == 3 and cat == "logStatusError" and text in m for st, cat, m in log[n:]), log[n:]


def _restart(s) -> None:
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()


def test_controller_fmu_refuses_invalid_calls(paper) -> None:
    log, cb = _logger()
    s, vr = paper.slave(1, callbacks=cb)
    _raises(log, s.doStep, 0.0, 1e-4, text="not allowed in state 'instantiated'")
    _raises(log, s.doStep, 0.0, 1e-4, text="not allowed in state 'error'")  # stays in the error state
    _restart(s)
    _raises(log, s.doStep, 0.0, 0.0, text="communicationStepSize must be > 0")
    _restart(s)
    _raises(log, s.doStep, 0.0, -1e-4, text="communicationStepSize must be > 0")
    _restart(s)
    _raises(log, s.doStep, 0.0, float("nan"), text="communicationStepSize must be > 0")
    _restart(s)
    _raises(log, s.setReal, [vr["x[1,1]"]], [float("nan")], text="must be finite")
    _restart(s)
    _raises(log, s.setReal, [vr["y_2[3]"]], [float("inf")], text="must be finite")
    _restart(s)
    _raises(log, s.setReal, [vr["u[1]"]], [1.0], text="not settable")
    _restart(s)
    _raises(log, s.getReal, [10 ** 6], text="unknown valueReference")
    _restart(s)
    _raises(log, s.doStep, 1.0, 1e-4, text="is not the FMU's time")
    _restart(s)
    _raises(log, s.exitInitializationMode, text="not allowed in state 'step complete'")
    _restart(s)
    _raises(log, s.getFMUstate, text="not supported")
    _restart(s)
    s.doStep(0.0, 1e-4)  # after all that, a valid step from a reset instance gives the fresh instance's u
    u = s.getReal([vr["u[1]"], vr["u[2]"], vr["u[3]"]])
    fresh, _ = paper.slave(1, name="fresh")
    fresh.setupExperiment(startTime=0.0)
    fresh.enterInitializationMode()
    fresh.exitInitializationMode()
    fresh.doStep(0.0, 1e-4)
    assert u == fresh.getReal([vr["u[1]"], vr["u[2]"], vr["u[3]"]]) and np.all(np.isfinite(u))
    s.terminate()
    _raises(log, s.doStep, 1e-4, 1e-4, text="not allowed in state 'terminated'")
    s.freeInstance()
    fresh.freeInstance()


def test_closed_loop_fmu_refuses_invalid_calls(paper) -> None:
    log, cb = _logger()
    s, vr = paper.slave("closed_loop", callbacks=cb)
    _raises(log, s.getReal, [vr["y[1,1]"]], text="not allowed in state 'instantiated'")
    s.reset()
    _raises(log, s.setReal, [vr["step"]], [0.0], text="must be > 0")
    s.reset()
    _raises(log, s.setReal, [vr["x0[1,1,1]"]], [float("nan")], text="must be finite")
    s.reset()
    _raises(log, s.setInteger, [vr["method"]], [3], text="method must be 1 (rk4) or 2 (rk45)")
    _restart(s)
    _raises(log, s.setReal, [vr["step"]], [1e-4], text="fixed parameter")
    _restart(s)
    _raises(log, s.setReal, [vr["y[1,1]"]], [1.0], text="not settable")
    _restart(s)
    _raises(log, s.doStep, 0.0, 0.0, text="communicationStepSize must be > 0")
    s.reset()
    s.setupExperiment(startTime=0.0, stopTime=1e-3)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)
    _raises(log, s.doStep, 1e-3, 1e-3, text="would pass stopTime")
    s.freeInstance()


_CRASH_SCRIPT = r"""
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
d = sys.argv[1]
md = read_model_description(d)
bad = FMU2Slave(guid="{%s%n%s-wrong}", unzipDirectory=d,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="wrong-guid")
try:
    bad.instantiate()
    print("instantiated with a wrong GUID")
except Exception as exc:
    print("refused:", exc)
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x%s%n")
s.instantiate()
errors = 0
for call, args, ready in ((s.doStep, (0.0, 1e-4), False), (s.setReal, ([0], [float("nan")]), True),
                          (s.doStep, (0.0, -1.0), True), (s.doStep, (0.0, float("inf")), True),
                          (s.setReal, ([10**9], [1.0]), True), (s.getFMUstate, (), True),
                          (s.setDebugLogging, (True, ["no%such%category"]), True), (s.terminate, (), False)):
    if ready:
        s.reset(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    try:
        call(*args)
    except Exception:
        errors += 1
s.freeInstance()
print("errors", errors)
"""


@pytest.mark.subprocess
def test_invalid_calls_never_crash_the_importer(paper) -> None:
    """In a separate process: a wrong GUID holding printf directives (logged safely), bad calls, '%' in the instance
    name; exit code 0."""
    p = subprocess.run([sys.executable, "-c", _CRASH_SCRIPT, str(paper.dirs[2])], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "refused: Failed to instantiate model" in p.stdout and "errors 8" in p.stdout, p.stdout
    assert "-wrong} is not this binary's" in p.stdout and "%n" not in p.stdout


# --------------------------------------------------------------------------------------------
# Refusals on the command line: one line, exit 2


def test_design_with_faults_is_refused(capsys, tmp_path) -> None:
    code, out, err = _cli(capsys, "codegen", str(ROOT / "examples" / "jin2023_uav_faults.toml"), "--fmu", "-o",
                          str(tmp_path / "g"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "faults:" in err and "no faults" in err and not (tmp_path / "g").exists()


def test_without_fmpy_the_option_says_how_to_install_it(capsys, tmp_path, monkeypatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "fmpy" else real(name, *a))
    code, out, err = _cli(capsys, "codegen", "--fmu", "-o", str(tmp_path / "g"))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--fmu" in err and "pip install 'mascot[fmu]'" in err and not (tmp_path / "g").exists()


def test_without_build_the_folders_are_written_but_not_zipped(capsys, tmp_path) -> None:
    out = tmp_path / "g"
    code, stdout, err = _cli(capsys, "codegen", str(CHAIN3), "--fmu", "-o", str(out), "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert [e["built"] for e in s["fmu"]["fmus"]] == [False] * 4 and not list(out.glob("*.fmu"))
    md = out / "fmu" / "mascot_chain3_expressions_controller_2" / "modelDescription.xml"
    assert md.is_file() and (out / "fmu" / "Makefile").is_file()
    assert validate_fmu(str(md.parent)) == []  # the unpacked folder is already a valid model description
    assert "fmu/mascot_chain3_expressions_closed_loop/sources/fmi2Functions.h" in s["files"]
    assert not (md.parent / "binaries").exists()


@pytest.mark.slow
def test_report_fmu_says_which_fmus_were_built_and_validated(tmp_path) -> None:
    """``mascot report --fmu``: the generated-code section names the FMUs (the closed loop and one controller
    per agent: three for the two agents of region_scalar) and FMPy's two figures (validate_fmu, the
    closed-loop FMU against the compiled simulator)."""
    from pypdf import PdfReader

    from mascot.report_cmd import run_report

    out, _ = run_report(str(DESIGNS / "region_scalar.toml"), tmp_path / "r.pdf", force=False, simulate=True,
                        backend="c", fmu=True)
    text = " ".join(" ".join(p.extract_text() for p in PdfReader(out).pages).replace("-\n", "").split())
    assert "fmpy.validate_fmu: no problems in 3 FMUs" in text
    assert "region_scalar_closed_loop.fmu" in text and "within the tolerance 1e-09" in text


def test_report_fmu_needs_the_generated_code_section(capsys) -> None:
    from mascot.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["report", "--fmu", "--no-simulate", "-o", "never.pdf"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "--fmu" in err[0] and not Path("never.pdf").exists()
