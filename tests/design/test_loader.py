"""Tests of mascot.design.loader / mascot.design.schema: the design format v1 and its errors.

References: the paper's Section IV values (read off the text by hand) and hand
derivations stated beside each assertion.
"""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest

from mascot.kernel.errors import DesignError
from mascot.design.loader import load_design, loads_design
from _paths import DESIGNS, ROOT

EXAMPLE = ROOT / "examples" / "jin2023_uav.toml"


def paper_text() -> str:
    return EXAMPLE.read_text(encoding="utf-8")


def with_replaced(old: str, new: str, text: str | None = None) -> str:
    text = paper_text() if text is None else text
    assert old in text, old
    return text.replace(old, new, 1)


def error_of(text: str) -> DesignError:
    with pytest.raises(DesignError) as info:
        loads_design(text, source="d.toml")
    return info.value


def test_embedded_default_is_the_example_file():
    embedded = resources.files("mascot.design.data").joinpath("jin2023_uav.toml").read_bytes()
    assert embedded == EXAMPLE.read_bytes()
    assert load_design().text_sha256 == load_design(EXAMPLE).text_sha256


def test_paper_values_resolved():
    d = load_design()
    assert (d.system.agents, d.system.order, d.system.dim, d.system.inputs) == (4, 2, 3, 3)
    # Section IV: A and H = diag(1, 0, 0, 0)
    np.testing.assert_array_equal(d.graph.adjacency, [[0, 1, 1, 0], [1, 0, 0, 0], [1, 0, 0, 1], [0, 0, 1, 0]])
    np.testing.assert_array_equal(d.graph.pinning, [1, 0, 0, 0])
    a = d.agents[2]
    np.testing.assert_array_equal(a.C[0], 100 * np.eye(3))
    np.testing.assert_array_equal(a.C[1], 200 * np.eye(3))
    np.testing.assert_array_equal(a.Upsilon[0], 0.01 * np.eye(3))
    # G^1 = I, G^2 = diag(l/I_phi, l/I_theta, l/I_psi): λ_max(G Gᵀ) = (0.26/0.00112)² by hand
    assert a.g_bounds[0] == pytest.approx(1.0)
    assert a.g_bounds[1] == pytest.approx((0.26 / 0.00112) ** 2, rel=1e-12)
    assert a.g_bounds_computed == (True, True)
    assert a.observer.order == 2 and a.observer.subsystems == (2,)
    np.testing.assert_array_equal(a.observer.gains[2][1], 100 * np.eye(3))
    np.testing.assert_allclose(a.network.centers, [-3, -2, -1, 0, 1, 2, 3])
    assert a.network.rules == 7
    np.testing.assert_array_equal(a.analysis.Q[2], np.eye(6))
    assert a.uncertainty[2] == ("0.3*x2[0]", "0.3*x2[1]", "0.3*x2[2]")
    np.testing.assert_array_equal(a.initial_state, [10, 10, 10, 0, 0, 0])
    assert d.claims["lambda_max_delta"] == 4.4142


def test_per_agent_overrides_and_gain_forms():
    d = load_design(DESIGNS / "chain3_expressions.toml")
    a1, a2, a3 = d.agents
    np.testing.assert_array_equal(a1.C[0], 30 * np.eye(2))
    np.testing.assert_array_equal(a2.C[0], 40 * np.eye(2))  # agents[2].controller overrides C
    assert a3.k == 0.25 and a1.k == 0.5
    np.testing.assert_array_equal(a1.observer.gains[3][0], [[30, 1], [0, 30]])  # full matrix form
    np.testing.assert_array_equal(a1.network.learning_gain[3], np.diag([5.0, 8.0]))  # diagonal form, per q
    np.testing.assert_array_equal(a3.observer.gains[2][2], 300 * np.eye(2))
    assert a1.analysis.b == {1: 1.0, 2: 1.0, 3: 0.5}
    assert a1.g_bounds_computed == (True, True, True)


@pytest.mark.parametrize(
    "old, new, key, fragment",
    [
        ("order = 2                         # paper: x^1", "ordre = 2 #", "system.ordre", "unknown key 'ordre'"),
        ("[claims]", "[claimz]", "claimz", "did you mean 'claims'"),
        ("adjacency = [[0, 1, 1, 0],", "adjacency = [[0, 1, 1, 0.5],", "graph.adjacency", "a_14"),
        ("[1, 0, 0, 1],\n             [0, 0, 1, 0]]", "[1, 0, 0, -1],\n             [0, 0, -1, 0]]", "graph.adjacency", "negative"),
        ("[1, 0, 0, 0],\n             [1, 0, 0, 1]", "[1, 0, 0, 0],\n             [1, 0, 1, 1]", "graph.adjacency", "self-loop"),
        ("pinning = [1, 0, 0, 0]", "pinning = [0, 0, 0, 0]", "graph.pinning", "leader"),
        ("pinning = [1, 0, 0, 0]", "pinning = [1, 0, 0]", "graph.pinning", "expected 4"),
        ("C = [100, 200]", "C = [100, 200, 300]", "controller.C", "expected 2 gains"),
        ("C = [100, 200]", "C = [100, [200, 200]]", "controller.C[2]", "3 diagonal"),
        ("C = [100, 200]", "C = [100, -200]", "controller.C[2]", "positive definite"),
        ("C = [100, 200]", "C = [100, [[200, 1, 0], [0, 200, 0], [0, 0, 200]]]", "controller.C[2]", "symmetric"),
        ("k = 2.0 ", "k = -2.0 ", "controller.k", "> 0"),
        ("k = 2.0 ", "k = nan ", "controller.k", "finite"),
        ("k = 2.0 ", "k = \"2\" ", "controller.k", "number"),
        ("filter_time_constants = [0.01]", "filter_time_constants = [0.0]", "controller.filter_time_constants[1]", "positive definite"),
        ("variant = \"as-printed\"", "variant = \"printed\"", "controller.variant", "as-printed"),
        ("gains = [[100, 100]]", "gains = [[100, 100, 100]]", "observer.gains[1]", "r = 2"),
        ("subsystems = [2]                  # paper: only q = 2 carries a disturbance",
         "subsystems = [3] #", "observer.subsystems[1]", "1..2"),
        ("width = 1.0 ", "width = 0.0 ", "network.width", "> 0"),
        ("Q = 1.0", "Q = [1, 1, 1]", "analysis.Q", "6 diagonal"),
        ("model = \"quadrotor_attitude\"", "model = \"quadcopter\"", "system.model", "unknown model"),
        ("dim = 3 ", "dim = 2 ", "system.dim", "has dim = 3"),
        ("lambda_max_delta = 4.4142", "lambda_max_deltas = 4.4142", "claims.lambda_max_deltas", "unknown claim"),
        ("initial_state = [5, 5, 5, 0, 0, 0]", "initial_state = [5, 5, 5, 0, 0]", "agents[2].initial_state", "6 values"),
        ("\"0.2*x2[0]\", \"0.2*x2[1]\"", "\"0.2*x2[3]\", \"0.2*x2[1]\"", "agents[2].uncertainty.2[1]", "x2[0..2]"),
        ("\"0.2*x2[0]\", \"0.2*x2[1]\"", "\"__import__('os')\", \"0.2*x2[1]\"", "agents[2].uncertainty.2[1]", ""),
        ("\"0.2*x2[0]\", \"0.2*x2[1]\"", "\"t*x2[0]\", \"0.2*x2[1]\"", "agents[2].uncertainty.2[1]", "unknown name 't'"),
        ("\"5*sin(0.5*t) + 10\"", "\"5*system(0.5*t) + 10\"", "agents[2].disturbance.2[1]", "not allowed"),
        ("uncertainty = { 2 = [\"0.2*x2[0]\"", "uncertainty = { 3 = [\"0.2*x2[0]\"", "agents[2].uncertainty.3", "1..2"),
        ("t_final = 20.0", "t_final = -1.0", "simulation.t_final", "greater than 0"),
        ("step = 1e-4", "step = 30.0", "simulation.step", "longer than t_final"),
    ],
)
def test_bad_values_name_their_key(old, new, key, fragment):
    err = error_of(with_replaced(old, new))
    assert err.key == key, str(err)
    assert fragment in err.message, str(err)
    assert str(err).startswith(f"d.toml: {key}: ")
    assert "\n" not in str(err)


def test_g_bound_below_the_computed_one_is_refused():
    # λ_max(G²G²ᵀ) = (0.26/0.00112)² = 53890.306..., so 53890.0 is not a bound (Assumption 3)
    text = with_replaced("filter_time_constants = [0.01]", "filter_time_constants = [0.01]\ng_bounds = [1.0, 53890.0]")
    err = error_of(text)
    assert err.key == "controller.g_bounds[2]" and "below" in err.message
    ok = loads_design(with_replaced("filter_time_constants = [0.01]", "filter_time_constants = [0.01]\ng_bounds = [1.0, 6e4]"))
    assert ok.agents[0].g_bounds == (1.0, 6e4) and ok.agents[0].g_bounds_computed == (False, False)


def test_state_dependent_G_needs_a_given_bound():
    text = (DESIGNS / "feasible_scalar.toml").read_text().replace('G = { 1 = [["1"]]', 'G = { 1 = [["2 + sin(x1[0])"]]')
    err = error_of(text)
    assert err.key == "controller.g_bounds" and "depends on the state" in err.message
    fixed = text.replace("filter_time_constants = [0.05]", "filter_time_constants = [0.05]\ng_bounds = [9.0, 4.0]")
    assert loads_design(fixed).agents[0].g_bounds == (9.0, 4.0)


def test_wrong_number_of_agents():
    text = paper_text()
    cut = text.rindex("[[agents]]")
    err = error_of(text[:cut] + "[simulation]\nt_final = 1.0\n")
    assert err.key == "agents" and "expected 4" in err.message


def test_files_that_are_not_designs(tmp_path):
    with pytest.raises(DesignError, match="no such file"):
        load_design(tmp_path / "missing.toml")
    with pytest.raises(DesignError, match="is a directory"):
        load_design(tmp_path)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("name = \"caf\xe9\"\n".encode("latin-1"))
    with pytest.raises(DesignError, match="not UTF-8"):
        load_design(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [\n")
    with pytest.raises(DesignError, match="not valid TOML"):
        load_design(broken)


@pytest.mark.slow
def test_every_shipped_design_loads():
    for path in [*sorted((ROOT / "examples").glob("*.toml")), *sorted(DESIGNS.glob("*.toml"))]:
        d = load_design(path)
        assert len(d.agents) == d.system.agents
        assert tomllib.loads(path.read_text())["name"] == d.name
