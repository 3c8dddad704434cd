"""Extreme magnitudes in a design: inside the documented limits or refused naming the key, never a raw warning.

docs/limits.md: every number of a design has magnitude at most 1e12, and where its size
matters (graph weights and pinning gains, model parameters: an inertia divides) it is 0
or at least 1e-12. The references are those documented limits and the design's own
numbers (an edge of weight 1e308 and an inertia of 1e-308 are beyond them; 1e12 and
1e-12 are at them), not mascot's output; and Lemma 4's fact that a connected graph with a
pinned agent gives L + H positive definite, whatever the (finite) weights. Before the
limits covered weights, parameters and initial states, such designs printed numpy's
``RuntimeWarning: overflow encountered ...`` lines and called an overflow "not positive
definite".
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mascot.kernel.errors import DesignError
from mascot.design.loader import loads_design
from _paths import ROOT

PAPER = (ROOT / "examples" / "jin2023_uav.toml").read_text(encoding="utf-8")
SCALAR = (ROOT / "tests" / "data" / "designs" / "feasible_scalar.toml").read_text(encoding="utf-8")
ADJ = "adjacency = [[0, 1, 1, 0],\n             [1, 0, 0, 0],\n             [1, 0, 0, 1],\n             [0, 0, 1, 0]]"


def _edit(text: str, *pairs: tuple[str, str]) -> str:
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def _weights(a12: str, a13: str = "1", a34: str = "1") -> tuple[str, str]:
    """The paper's graph with its three edges weighted (symmetric, so only the weights are extreme)."""
    return ADJ, (f"adjacency = [[0, {a12}, {a13}, 0],\n             [{a12}, 0, 0, 0],\n"
                 f"             [{a13}, 0, 0, {a34}],\n             [0, 0, {a34}, 0]]")


def _ring(weight: str) -> tuple[str, str]:
    return ADJ, f'kind = "ring"\nweight = {weight}'


FIRST_AGENT = "[[agents]]\ninitial_state = [0, 0, 0, 0, 0, 0]"

REFUSED = {  # design edit -> the key the one-line error must name
    "inertia 1e-308": ([("I_phi = 0.00623", "I_phi = 1e-308")], "system.parameters.I_phi"),
    "inertia 1e-13 (just beyond)": ([("I_phi = 0.00623", "I_phi = 1e-13")], "system.parameters.I_phi"),
    "arm 1e13 (just beyond)": ([("arm = 0.26", "arm = 1e13")], "system.parameters.arm"),
    "agent's inertia 1e-308": ([(FIRST_AGENT, "[[agents]]\nparameters = { I_psi = 1e-308 }\n"
                                 "initial_state = [0, 0, 0, 0, 0, 0]")], "agents[1].parameters.I_psi"),
    "edge weight 1e308": ([_weights("1e308")], "graph.adjacency[1][2]"),
    "edge weight 1e13": ([_weights("1e13")], "graph.adjacency[1][2]"),
    "edge weight 1e-300": ([_weights("1e-300")], "graph.adjacency[1][2]"),
    "ring weight 1e308": ([_ring("1e308")], "graph.weight"),
    "ring weight 1e-13": ([_ring("1e-13")], "graph.weight"),
    "edge list default weight 1e13": ([(ADJ, "edges = [[1, 2], [1, 3], [3, 4]]\nweight = 1e13")], "graph.weight"),
    "pinning 1e308": ([("pinning = [1, 0, 0, 0]", "pinning = [1e308, 0, 0, 0]")], "graph.pinning[1]"),
    "pinning table 1e-300": ([("pinning = [1, 0, 0, 0]", "pinning = { 1 = 1e-300 }")], "graph.pinning.1"),
    "initial state 1e13": ([("initial_state = [5, 5, 5, 0, 0, 0]", "initial_state = [1e13, 5, 5, 0, 0, 0]")],
                           "agents[2].initial_state[1]"),
    "claimed number 1e308": ([("lambda_max_delta = 4.4142", "lambda_max_delta = 1e308")], "claims.lambda_max_delta"),
}

#: At the limits: every weight, pinning gain, inertia, arm and initial state at 1e12 or 1e-12.
AT_LIMITS = [("I_phi = 0.00623", "I_phi = 1e-12"), ("arm = 0.26", "arm = 1e12"), _weights("1e12", "1e12", "1e-12"),
             ("pinning = [1, 0, 0, 0]", "pinning = [1e12, 0, 0, 1e-12]"),
             ("initial_state = [15, 15, 15, 0, 0, 0]", "initial_state = [1e12, -1e12, 1e12, 1e12, 0, -1e12]")]


@pytest.mark.parametrize("edits, key", REFUSED.values(), ids=list(REFUSED))
def test_numbers_beyond_the_limits_are_refused_naming_the_key(edits, key):
    with pytest.raises(DesignError) as info:
        loads_design(_edit(PAPER, *edits), source="d.toml")
    assert info.value.key == key and "\n" not in str(info.value), str(info.value)


def test_numbers_at_the_limits_are_accepted():
    d = loads_design(_edit(PAPER, *AT_LIMITS), source="d.toml")
    assert d.graph.adjacency[0, 1] == 1e12 and d.graph.adjacency[2, 3] == 1e-12 and d.graph.pinning[3] == 1e-12
    assert d.agents[3].initial_state[1] == -1e12 and d.system.parameters["I_phi"] == 1e-12


def test_a_derived_gain_that_overflows_is_refused_naming_the_key():
    """c = 1e12 is inside the limits, but G^2 = c^20 = 1e240 makes G Gᵀ overflow: refused, not a warning."""
    text = _edit(SCALAR, ("parameters = { c = 2.0 }", "parameters = { c = 1e12 }"),
                 ('2 = [["c"]]', '2 = [["c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c"]]'))
    with pytest.raises(DesignError) as info:
        loads_design(text, source="d.toml")
    assert info.value.key == "system.G.2" and "λ_max(G^2 G^2ᵀ)" in str(info.value)


def _check(tmp_path: Path, name: str, text: str, *args: str) -> subprocess.CompletedProcess:
    p = tmp_path / f"{name}.toml"
    p.write_text(text, encoding="utf-8")
    return subprocess.run([sys.executable, "-W", "error", "-m", "mascot", "check", str(p), *args],
                          capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)


CORPUS = {  # through the command line with every warning an error: the three examples, refused
    "inertia 1e-308": REFUSED["inertia 1e-308"][0],
    "edge weight 1e308": REFUSED["edge weight 1e308"][0],
    "ring weight 1e308": REFUSED["ring weight 1e308"][0],
    "derived G overflow": None,
}


@pytest.mark.subprocess
@pytest.mark.parametrize("name", list(CORPUS))
def test_cli_refuses_extreme_designs_with_one_line_and_no_warning(tmp_path, name):
    if CORPUS[name] is None:
        text = _edit(SCALAR, ("parameters = { c = 2.0 }", "parameters = { c = 1e12 }"),
                     ('2 = [["c"]]', '2 = [["c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c*c"]]'))
    else:
        text = _edit(PAPER, *CORPUS[name])
    r = _check(tmp_path, "d", text)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("error: ") and "Warning" not in r.stderr, r.stderr


#: Two designs at the limits, each on one scale (a graph whose weights span 1e24 is beyond double precision:
#: λ_min(L + H) ~ 1e-12 is below the rounding of λ_max ~ 1e12, whatever the code).
SCALED = {"huge": [("I_phi = 0.00623", "I_phi = 1e-12"), ("arm = 0.26", "arm = 1e12"), _weights("1e12", "1e12", "1e12"),
                   ("pinning = [1, 0, 0, 0]", "pinning = [1e12, 0, 0, 0]"),
                   ("initial_state = [15, 15, 15, 0, 0, 0]", "initial_state = [1e12, -1e12, 1e12, 1e12, 0, -1e12]")],
          "tiny": [("I_phi = 0.00623", "I_phi = 1e12"), ("arm = 0.26", "arm = 1e-12"),
                   _weights("1e-12", "1e-12", "1e-12"), ("pinning = [1, 0, 0, 0]", "pinning = [1e-12, 0, 0, 0]")]}


@pytest.mark.subprocess
@pytest.mark.parametrize("scale", list(SCALED))
def test_cli_at_the_limits_checks_without_a_warning_and_lemma4_holds(tmp_path, scale):
    r = _check(tmp_path, "limits", _edit(PAPER, *SCALED[scale]), "--json")
    assert r.returncode in (0, 1) and r.stderr == "", r.stderr
    lemma4 = json.loads(r.stdout)["lemma4"]
    assert lemma4["positive_definite"] is True  # connected and pinned: L + H ≻ 0 (Lemma 4), not an overflow


@pytest.mark.subprocess
def test_cli_observer_gains_at_the_limit_give_no_warning(tmp_path):
    r = _check(tmp_path, "observer", _edit(PAPER, ("gains = [[100, 100]]", "gains = [[1e-12, 1e-12]]")))
    assert r.returncode in (0, 1) and r.stderr == "", r.stderr


@pytest.mark.subprocess
def test_a_warning_that_still_arises_is_one_line():
    """What numpy or scipy warns reaches stderr as one line, not Python's source-line block (mascot/warning_lines.py).

    No design of this corpus warns any more, so the warning is raised here, in a child running the CLI's hook."""
    code = ("import warnings, mascot.warning_lines as w; w.install(); import numpy as np; "
            "np.array([1e308]) * np.array([1e308])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    lines = r.stderr.splitlines()
    assert r.returncode == 0 and len(lines) == 1, r.stderr
    assert lines[0] == "warning: RuntimeWarning: overflow encountered in multiply (<string>:1)", r.stderr
