"""Runtime inputs of the compiled simulator (mascot.simulate.compiled.runtime_inputs, .build's structure cache).

Designs that differ only in initial states and plant-only parameters (here the
disturbance phases of examples/jin2023_uav_phases.toml) must generate the same
sources apart from the runtime defaults, share one build, and still each simulate
their own values. References: the CasADi RK4 backend (mascot.simulate.simulation.simulate) on
the same design, step and grid, an independent implementation of the same closed loop;
and the paper example (examples/jin2023_uav.toml), which the phases design equals at
phase 0.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
import tomli_w
import tomllib

from mascot.simulate.compiled.build_cache import cache_root, cached_build

from mascot.simulate.compiled.backend import simulate_c
from mascot.simulate.compiled.project import RUNTIME_FILES, generate_project
from mascot.codegen.generated_files import code_text
from mascot.simulate.compiled.runtime_inputs import read_inputs, runtime_inputs, write_inputs
from mascot.kernel.errors import SolverError
from mascot.design.loader import load_design, loads_design
from mascot.simulate.simulation import simulate
from mascot.symbolic.agent import controller_function
from mascot.symbolic.closed_loop import build_closed_loop
from mascot.symbolic.plant import plant_function, plant_parameters

from _cache import build_cache
from _paths import ROOT

EXAMPLES = ROOT / "examples"
PHASES = EXAMPLES / "jin2023_uav_phases.toml"
needs_cc = pytest.mark.build


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    """A build cache of this module's own, so the build counts below are exact."""
    with build_cache(tmp_path_factory.mktemp("runtime-cache")) as root:
        yield root


def _variant(phases: dict[int, list[float]], x0: dict[int, list[float]] | None = None):
    """The phases design with these agents' phases (rad) and initial states replaced."""
    doc = tomllib.loads(PHASES.read_text())
    for i, ph in phases.items():
        doc["agents"][i - 1]["parameters"] = {f"ph{k}": float(v) for k, v in enumerate(ph, 1)}
    for i, x in (x0 or {}).items():
        doc["agents"][i - 1]["initial_state"] = x
    return loads_design(tomli_w.dumps(doc), source="variant")


def test_plant_parameters_are_the_ones_only_the_plant_uses() -> None:
    d = load_design(PHASES)
    assert [plant_parameters(d, a) for a in d.agents] == [("ph1", "ph2", "ph3")] * 4
    # a parameter the leader uses is not plant-only, nor are the model's I_phi, arm, ...
    doc = tomllib.loads(PHASES.read_text())
    doc["leader"]["output"][0] = "sin(0.4*t + ph1)"
    doc["system"]["parameters"]["ph1"] = 0.0
    d2 = loads_design(tomli_w.dumps(doc))
    assert plant_parameters(d2, d2.agents[0]) == ("ph2", "ph3")
    assert not set(plant_parameters(d2, d2.agents[0])) & {"I_phi", "I_theta", "I_psi", "arm"}


def test_phases_design_at_phase_zero_is_the_paper_example() -> None:
    paper, phased = load_design(EXAMPLES / "jin2023_uav.toml"), load_design(PHASES)
    rng = np.random.default_rng(4)
    for a, b in zip(paper.agents, phased.agents):
        f, g = plant_function(paper, a), plant_function(phased, b, runtime=True)
        for _ in range(5):
            t, x, u = rng.uniform(0, 20), rng.normal(size=6), rng.normal(size=3)
            np.testing.assert_allclose(np.array(g(t, x, u, np.zeros(3))), np.array(f(t, x, u)), rtol=1e-15, atol=1e-12)


def test_runtime_plant_takes_the_phase_as_input() -> None:
    d = load_design(PHASES)
    a = d.agents[0]
    g = plant_function(d, a, runtime=True)
    x, u = np.zeros(6), np.zeros(3)
    # hand derivation: at x = 0, u = 0 the rate equation is x2' = d^2(t) = 2 sin(t + ph1) + 15, ...
    xdot = np.array(g(0.3, x, u, [0.5, 0.0, 0.0])).ravel()
    assert xdot[3] == pytest.approx(2 * np.sin(0.3 + 0.5) + 15, rel=1e-14)
    assert xdot[4] == pytest.approx(2 * np.cos(0.3) + 15, rel=1e-14)


def test_controllers_do_not_depend_on_plant_only_parameters() -> None:
    a, b = load_design(PHASES), _variant({1: [1.0, 2.0, 3.0]})
    for x, y in zip(a.agents, b.agents):
        fa = controller_function(a, x, variant="as-printed").function
        fb = controller_function(b, y, variant="as-printed").function
        assert fa is fb


@pytest.mark.slow
def test_sources_differ_only_in_the_runtime_files(tmp_path) -> None:
    a = load_design(PHASES)
    b = _variant({2: [0.1, 0.2, 0.3], 4: [3.0, -1.0, 0.5]}, {3: [1, 2, 3, 0.5, 0, 0]})
    ga = generate_project(a, tmp_path / "a")
    gb = generate_project(b, tmp_path / "b")
    assert ga.manifest["structure"] == gb.manifest["structure"]
    assert ga.manifest["hash"] != gb.manifest["hash"]
    for f in ga.files:  # comments may differ: mascot_agent.h states the accuracy at x(0)
        same = code_text(tmp_path / "a" / f) == code_text(tmp_path / "b" / f)
        assert same or f in RUNTIME_FILES, f
    assert (tmp_path / "a" / "mascot_inputs.h").read_text() != (tmp_path / "b" / "mascot_inputs.h").read_text()
    # a structural change (a gain) changes the structure
    doc = tomllib.loads(PHASES.read_text())
    doc["network"]["leakage"] = 3.0
    gc = generate_project(loads_design(tomli_w.dumps(doc)), tmp_path / "c")
    assert gc.manifest["structure"] != ga.manifest["structure"]


def test_inputs_file_round_trip(tmp_path) -> None:
    d = _variant({3: [0.25, 0.5, 0.75]})
    inp = runtime_inputs(d)
    assert inp.labels[6:9] == ["agents[3].parameters.ph1", "agents[3].parameters.ph2", "agents[3].parameters.ph3"]
    x0, p = read_inputs(write_inputs(tmp_path / "i.bin", inp))
    np.testing.assert_array_equal(x0, [0, 0, 0, 0, 0, 0, 5, 5, 5, 0, 0, 0, 10, 10, 10, 0, 0, 0, 15, 15, 15, 0, 0, 0])
    np.testing.assert_array_equal(p, [0, 0, 0, 0, 0, 0, 0.25, 0.5, 0.75, 0, 0, 0])


@pytest.mark.slow
@needs_cc
def test_one_build_serves_every_phase_and_initial_state(cache) -> None:
    base = load_design(PHASES)
    other = _variant({1: [2.0, -1.0, 0.7], 3: [1.5, 0.0, -2.5]}, {2: [3, 6, 4, 0.2, 0, 0]})
    first = cached_build(base)
    stamp = (first / ".complete").stat().st_mtime_ns
    assert cached_build(other) == first and (first / ".complete").stat().st_mtime_ns == stamp
    assert len([p for p in cache_root().iterdir() if p.name.startswith("c-")]) == 1
    T, h = 0.5, 1e-4
    for d in (base, other):
        loop = build_closed_loop(d)
        ref = simulate(loop, T, h, output_step=1e-2)
        got = simulate_c(d, T, h, output_step=1e-2, loop=loop, project=first)
        assert got.w.shape == ref.w.shape
        np.testing.assert_allclose(got.w, ref.w, rtol=1e-10, atol=1e-10)
    # and the two designs really do move differently (the test can fail)
    a = simulate_c(base, T, h, output_step=1e-2, project=first)
    b = simulate_c(other, T, h, output_step=1e-2, project=first)
    assert np.max(np.abs(a.w - b.w)) > 1e-2


@pytest.mark.subprocess
@needs_cc
def test_simulator_refuses_inputs_of_another_size(tmp_path) -> None:
    exe = cached_build(load_design(PHASES)) / "mascot_sim"
    paper = load_design(EXAMPLES / "jin2023_uav.toml")  # no runtime parameters: 0 of 12
    bad = write_inputs(tmp_path / "bad.bin", runtime_inputs(paper))
    p = subprocess.run([str(exe), "-i", str(bad), str(tmp_path / "o.bin")], capture_output=True, text=True)
    assert p.returncode == 2 and "24 initial-state and 0 parameter values, this simulator takes 24 and 12" in p.stderr
    (tmp_path / "junk.bin").write_bytes(b"not inputs at all, 32 bytes....")
    p = subprocess.run([str(exe), "-i", str(tmp_path / "junk.bin"), str(tmp_path / "o.bin")], capture_output=True,
                       text=True)
    assert p.returncode == 2 and "not a mascot runtime inputs file" in p.stderr
    with pytest.raises(SolverError, match="exit code 2"):
        simulate_c(paper, 0.01, 1e-4, project=exe.parent)
