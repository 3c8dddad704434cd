"""Fuzzing the loader: whatever a design file holds, the only error is DesignError."""

from __future__ import annotations

import copy
import tomllib

import pytest

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot.kernel.errors import DesignError
from mascot.design.loader import loads_design
from mascot.design.schema import validate_document

from _documents import key_paths
from _paths import ROOT

EXAMPLE = ROOT / "examples" / "jin2023_uav.toml"
BASE = tomllib.loads(EXAMPLE.read_text())

junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=30),
    st.lists(st.floats(-1e3, 1e3), max_size=7),
    st.lists(st.lists(st.integers(-3, 3), max_size=4), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
    st.sampled_from(["sin(t)", "x2[9]", "__class__", "lambda: 0", "1e999", "2**99999", "x1[0]*", "os.system"]),
)


PATHS = [p for p in key_paths(BASE) if p]


def _set(doc, path, value, delete=False):
    node = doc
    for p in path[:-1]:
        node = node[p]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(PATHS), junk, st.booleans()), min_size=1, max_size=3))
def test_mutated_documents_raise_only_design_errors(mutations):
    doc = copy.deepcopy(BASE)
    for path, value, delete in mutations:
        try:
            _set(doc, path, value, delete=delete)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced the parent
    try:
        model = validate_document(doc)
    except DesignError:
        return
    from mascot.design.resolver import Resolver  # the resolution step on the validated model

    try:
        Resolver(model, "<fuzz>", "").design()
    except DesignError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_raises_only_design_errors(text):
    try:
        loads_design(text)
    except DesignError:
        pass
