"""Fault schedules that are valid but probably not meant: a warning naming the entries (docs/design-format.md)."""

from __future__ import annotations


import pytest

from mascot.kernel.errors import MascotWarning
from mascot.design.loader import loads_design
from _paths import ROOT

FAULTS = (ROOT / "examples" / "jin2023_uav_faults.toml").read_text(encoding="utf-8")  # link 3-4 lost in [5, 10) s


def _load(extra: str):
    with pytest.warns(MascotWarning) as record:
        loads_design(FAULTS + extra, source="t.toml")
    return [str(w.message) for w in record if issubclass(w.category, MascotWarning)]


def test_a_fault_after_the_horizon_is_named():
    notes = _load('\n[[faults]]\nkind = "leader-loss"\nagents = [1]\nstart = 30.0\n')
    assert notes == ["t.toml: faults[3]: starts at 30 s, at or after the horizon t_final = 20 s: it never acts"]


def test_overlapping_faults_on_one_edge_name_the_one_in_force():
    notes = _load('\n[[faults]]\nkind = "link-weight"\nagents = [4, 3]\nweight = 2.0\nstart = 8.0\nend = 12.0\n')
    assert notes == ["t.toml: faults[3] overlaps faults[1] on the edge 3–4 during [8, 10) s: faults[3], later in "
                     "the list, is the one in force"]


def test_disjoint_and_additive_faults_are_quiet(recwarn):
    loads_design(FAULTS + '\n[[faults]]\nkind = "link-weight"\nagents = [3, 4]\nweight = 2.0\nstart = 10.0\n'
                 '\n[[faults]]\nkind = "disturbance-step"\nagents = [1]\nsubsystem = 2\nvalue = [1, 0, 0]\nstart = 1.0\n'
                 '\n[[faults]]\nkind = "disturbance-step"\nagents = [1]\nsubsystem = 2\nvalue = [0, 1, 0]\nstart = 2.0\n')
    assert not [w for w in recwarn if issubclass(w.category, MascotWarning)]
