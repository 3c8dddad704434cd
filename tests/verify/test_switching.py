"""Switching topologies (issue 30): jump factors, average dwell time and the schedule's certificate (docs/check.md §5b).

References: a first-order pair of pinned scalar agents has V_σ = ½EᵀL̃_σE and no coordinate that jumps
(n = 1: no filter, so no ε), so the jump factors are generalised eigenvalues of two 2 x 2 matrices, worked
out by hand below; N₀ of a schedule is counted by hand from its definition; the scalar path examples are
checked against their own simulations (every sample within the certified bound).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mascot.design.loader import load_design, loads_design
from mascot.verify.check import check_design
from mascot.verify.switching import dwell_N0
from _cli import run_mascot
from _paths import DESIGNS, ROOT

PAIR = (DESIGNS / "switching_pair.toml").read_text()


def test_N0_by_hand():
    """N(t, s) ≤ N₀ + (t − s)/τ_a with switches at 1 and 2 s: the pair (1, 2) needs 2 − 1/τ_a, a single switch 1."""
    assert dwell_N0([1.0, 2.0], math.inf) == 2
    assert dwell_N0([1.0, 2.0], 2.0) == 2  # ⌈2 − 1/2⌉
    assert dwell_N0([1.0, 2.0], 1.0) == 1  # 2 − 1 = 1
    assert dwell_N0([1.0, 2.0], 0.5) == 1
    assert dwell_N0([0.0, 0.1, 0.2, 0.3], 1.0) == 4  # ⌈4 − 0.3⌉
    assert dwell_N0([], 1.0) == 0


def test_two_graphs_by_hand():
    """L̃₁ = [[2, −1], [−1, 2]] (linked, both pinned), L̃₂ = I (link lost). V_σ = ½EᵀL̃_σE, E continuous, so
    μ₁₂ = λ_max(L̃₂, L̃₁) = 1/λ_min(L̃₁) = 1 and μ₂₁ = λ_max(L̃₁) = 3; both rates 2(C − 1)λ_min(L̃_σ) = 18; the average
    dwell time must exceed ln 3/18 s. M = 0 (y^d = 0, n = 1), so V ≤ μ^N₀ V₀ = 3V₀ with N₀ = 1 (τ_a ≤ 1 s):
    certified, and while switching |y_i − y^d| ≤ √(2p [L̃_σ⁻¹]_ii), largest for L̃₂ = I."""
    rep = check_design(loads_design(PAIR))
    sw = rep.switching
    assert [m.kappa for m in sw.modes] == pytest.approx([18.0, 18.0], rel=1e-12)
    mu = {(a, b): v for a, b, v in sw.jumps}
    assert mu[(1, 2)] == pytest.approx(1.0, rel=1e-9) and mu[(2, 1)] == pytest.approx(3.0, rel=1e-9)
    assert sw.required_dwell == pytest.approx(math.log(3) / 18, rel=1e-9)
    assert rep.verdict == "certified" and sw.N0 == 1
    V0 = 0.5 * np.array([0.3, 0.3]) @ np.array([[2, -1], [-1, 2]]) @ np.array([0.3, 0.3])
    assert sw.V0 == pytest.approx(V0, rel=1e-9)
    assert 3 * V0 <= sw.p <= 3 * V0 * 10 ** (1 / 8) * (1 + 1e-9)  # the first level of the grid above 3V₀
    assert max(sw.tracking_bound) == pytest.approx(math.sqrt(2 * sw.p), rel=1e-9)


def test_the_examples_meet_and_violate_and_their_runs_agree(tmp_path):
    """examples/switching_meets.toml (one switch) is certified and its simulation keeps every sample within the
    certified tracking bound; examples/switching_violates.toml (40 switches in 2 s) is not certified, and says
    why with the dwell time; both run."""
    meets = check_design(load_design(ROOT / "examples" / "switching_meets.toml"))
    assert meets.verdict == "certified" and meets.switching.N0 == 1
    done = run_mascot("simulate", str(ROOT / "examples" / "switching_meets.toml"), "--json",
                      "--out", str(tmp_path / "meets"))
    assert done.returncode == 0, done.stderr
    sw = json.loads(done.stdout)["switching"]
    assert sw["verdict"] == "certified" and sw["within"]
    assert max(sw["max_tracking_error"]) < max(sw["tracking_bound"])
    bad = check_design(load_design(ROOT / "examples" / "switching_violates.toml"))
    assert bad.verdict == "rate-only" and not bad.switching.certified
    assert "dwell" in bad.switching.reason and bad.switching.min_dwell < bad.switching.required_dwell
    done = run_mascot("simulate", str(ROOT / "examples" / "switching_violates.toml"), "--json",
                      "--out", str(tmp_path / "violates"))
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["switching"]["verdict"] == "rate-only"


TOPOLOGIES = PAIR.replace('''[[faults]]
kind = "link-loss"
agents = [1, 2]
start = 1.0
end = 2.0
''', '''[[topologies]]
adjacency = [[0, 0], [0, 0]]
[switching]
times = [1.0, 2.0]
sequence = [1, 0]
''')


def test_a_switching_schedule_of_topologies_is_the_same_schedule():
    """[[topologies]] with [switching] times and sequence is the link-loss schedule of PAIR written as graphs: the
    same modes, jump factors, N₀ and level (an independent path: graphs replaced, not edges removed)."""
    a = check_design(loads_design(PAIR)).switching
    b = check_design(loads_design(TOPOLOGIES)).switching
    assert b.certified and [m.kappa for m in b.modes] == [m.kappa for m in a.modes]
    assert [j[:2] for j in b.jumps] == [j[:2] for j in a.jumps]
    assert [j[2] for j in b.jumps] == pytest.approx([j[2] for j in a.jumps], rel=1e-12)
    assert b.N0 == a.N0 and b.p == a.p
    assert b.schedule == a.schedule


def test_a_random_schedule_is_drawn_once_from_its_seed():
    text = TOPOLOGIES.replace("times = [1.0, 2.0]\nsequence = [1, 0]", "random = { mean_dwell = 0.2, seed = 7 }")
    one, two = (loads_design(text).faults for _ in range(2))
    assert [(f.start, f.end) for f in one] == [(f.start, f.end) for f in two] and len(one) > 2
    other = loads_design(text.replace("seed = 7", "seed = 8")).faults
    assert [f.start for f in other] != [f.start for f in one]
    sw = check_design(loads_design(text)).switching
    assert sw.schedule[0][2] == 1 and len(sw.schedule) == 2 * len(one) + (sw.schedule[-1][2] == 1) - (
        one[-1].end == math.inf)


@pytest.mark.parametrize("edit, key", [
    (("[switching]\ntimes = [1.0, 2.0]\nsequence = [1, 0]\n", ""), "switching"),
    (("sequence = [1, 0]", "sequence = [1]"), "switching.sequence"),
    (("sequence = [1, 0]", "sequence = [1, 2]"), "switching.sequence[2]"),
    (("times = [1.0, 2.0]", "times = [2.0, 1.0]"), "switching.times[2]"),
    (("times = [1.0, 2.0]\nsequence = [1, 0]", "random = { mean_dwell = 1e-6 }"), "switching.random.mean_dwell"),
    (("adjacency = [[0, 0], [0, 0]]", "adjacency = [[0, 1], [0, 0]]"), "topologies[1].adjacency"),
])
def test_bad_schedules_name_their_key(edit, key):
    from mascot.kernel.errors import DesignError

    with pytest.raises(DesignError) as exc:
        loads_design(TOPOLOGIES.replace(*edit))
    assert exc.value.key == key, exc.value
