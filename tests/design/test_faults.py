"""Tests of mascot.design.faults: validation of [[faults]] and the topology timeline, and the
Lemma 4 verdict `check` reports for every topology the faults produce.

References: the graphs are small enough to reason about by hand (which links are left,
which agents are still connected to a pinned one).
"""

from __future__ import annotations

import numpy as np
import pytest

from mascot.kernel.errors import DesignError
from mascot.design.faults import parse_faults, topology_at, topology_phases
from mascot.design.loader import default_design_text, loads_design
from mascot.verify.check import check_design

A = np.array([[0, 1, 1, 0], [1, 0, 0, 0], [1, 0, 0, 1], [0, 0, 1, 0]], float)  # Section IV
H = np.array([1, 0, 0, 0], float)


def parse(*entries):
    return parse_faults(list(entries), N=4, n=2, m=3, adjacency=A, pinning=H)


def test_link_loss_and_weight_timeline():
    faults = parse({"kind": "link-loss", "agents": [1, 2], "start": 5.0, "end": 10.0},
                   {"kind": "link-weight", "agents": [3, 4], "weight": 2.5, "start": 8.0})
    A7, _ = topology_at(7.0, A, H, faults)
    assert A7[0, 1] == A7[1, 0] == 0 and A7[2, 3] == 1
    A9, _ = topology_at(9.0, A, H, faults)
    assert A9[0, 1] == 0 and A9[2, 3] == A9[3, 2] == 2.5
    A12, _ = topology_at(12.0, A, H, faults)
    assert A12[0, 1] == 1 and A12[2, 3] == 2.5  # the weight change has no end
    phases = topology_phases(A, H, faults, 20.0)
    assert [(p.start, p.end) for p in phases] == [(0.0, 5.0), (5.0, 8.0), (8.0, 10.0), (10.0, 20.0)]
    np.testing.assert_array_equal(phases[0].adjacency, A)  # the fault-free graph first


def test_dropout_and_leader_loss():
    faults = parse({"kind": "dropout", "agents": [3], "mode": "vanish", "start": 1.0, "end": 2.0},
                   {"kind": "leader-loss", "agents": [1], "start": 3.0, "end": 4.0})
    A1, h1 = topology_at(1.5, A, H, faults)
    assert not A1[2].any() and not A1[:, 2].any() and h1[0] == 1
    _, h3 = topology_at(3.5, A, H, faults)
    assert h3[0] == 0
    phases = topology_phases(A, H, faults, 5.0)
    assert phases[0].start == 0.0 and np.array_equal(phases[0].pinning, H)


@pytest.mark.parametrize("entry, key, fragment", [
    ({"kind": "link-cut", "agents": [1, 2], "start": 0.0}, "faults[1].kind", "unknown fault kind"),
    ({"kind": "link-loss", "agents": [1, 4], "start": 0.0}, "faults[1].agents", "not linked"),
    ({"kind": "link-loss", "agents": [1], "start": 0.0}, "faults[1].agents", "expected 2 agents"),
    ({"kind": "link-loss", "agents": [1, 9], "start": 0.0}, "faults[1].agents[2]", "1..4"),
    ({"kind": "link-loss", "agents": [1, 2], "start": 3.0, "end": 2.0}, "faults[1].end", "end > start"),
    ({"kind": "link-loss", "agents": [1, 2]}, "faults[1].start", "missing"),
    ({"kind": "leader-loss", "agents": [2], "start": 0.0}, "faults[1].agents", "no leader link"),
    ({"kind": "dropout", "agents": [2], "mode": "sleep", "start": 0.0}, "faults[1].mode", "freeze"),
    ({"kind": "saturation", "limit": -1, "start": 0.0}, "faults[1].limit", "> 0"),
    ({"kind": "noise", "std": 0.1, "seed": -2, "start": 0.0}, "faults[1].seed", "non-negative"),
    ({"kind": "disturbance-step", "agents": [1], "subsystem": 3, "value": [1, 1, 1], "start": 0.0},
     "faults[1].subsystem", "1..2"),
    ({"kind": "disturbance-step", "agents": [1], "subsystem": 2, "value": [1, 1], "start": 0.0},
     "faults[1].value", "3 numbers"),
    ({"kind": "saturation", "limit": 1.0, "start": 0.0, "agent": [1]}, "faults[1].agent", "unknown key"),
])
def test_bad_faults_name_their_key(entry, key, fragment):
    with pytest.raises(DesignError) as info:
        parse(entry)
    assert info.value.key == key and fragment in info.value.message


def test_check_reports_every_topology():
    # losing 1-3 cuts agents 3, 4 off the only pinned agent: L + H is singular on [5, 10)
    text = default_design_text() + "\n[[faults]]\nkind = \"link-loss\"\nagents = [1, 3]\nstart = 5.0\nend = 10.0\n"
    j = check_design(loads_design(text)).to_json()
    topo = j["topologies"]
    assert [(t["start"], t["end"]) for t in topo] == [(0.0, 5.0), (5.0, 10.0), (10.0, 20.0)]
    assert [t["positive_definite"] for t in topo] == [True, False, True]
    assert topo[0]["lambda_max_delta"] == pytest.approx(j["lemma4"]["lambda_max_delta"])
    assert any("not positive definite from t = 5 s" in r for r in j["reasons"])
    # losing 1-2 leaves agent 2 unpinned and alone as well
    text2 = default_design_text() + "\n[[faults]]\nkind = \"link-loss\"\nagents = [1, 2]\nstart = 5.0\nend = 10.0\n"
    assert [t["positive_definite"] for t in check_design(loads_design(text2)).to_json()["topologies"]] == [True, False, True]


def test_no_faults_one_topology():
    j = check_design(loads_design(default_design_text())).to_json()
    assert len(j["topologies"]) == 1 and j["topologies"][0]["positive_definite"]
