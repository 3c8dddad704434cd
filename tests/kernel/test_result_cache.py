"""The result cache (kernel/result_cache.py): a result is computed once per design text and tool, never stale."""

from __future__ import annotations

import json
import math

import pytest

from mascot.kernel import result_cache
from mascot.kernel.result_cache import cached_result, tool_fingerprint


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path))
    monkeypatch.delenv("MASCOT_NO_CACHE", raising=False)
    return tmp_path


def _counting(value):
    calls = []

    def compute():
        calls.append(1)
        return value

    return compute, calls


def test_computed_once_per_design_text(cache):
    compute, calls = _counting({"summary": "κ = −1399", "table": [1.5, 2, None]})
    first = cached_result("t", "a" * 64, compute)
    again = cached_result("t", "a" * 64, compute)
    assert first == again == {"summary": "κ = −1399", "table": [1.5, 2, None]} and len(calls) == 1
    other = cached_result("t", "b" * 64, compute)  # another design text: computed
    assert other == first and len(calls) == 2
    assert len(list((cache / "results" / "t").glob("*.json"))) == 2


def test_floats_round_trip_exactly(cache):
    x = 0.1 + 0.2
    compute, _ = _counting([x, -2799.8000000000002, 1e-300])
    cached_result("t", "c" * 64, compute)
    assert cached_result("t", "c" * 64, compute) == [x, -2799.8000000000002, 1e-300]


def test_a_broken_entry_is_recomputed(cache):
    compute, calls = _counting({"v": 1})
    cached_result("t", "d" * 64, compute)
    (entry,) = (cache / "results" / "t").glob("*.json")
    entry.write_text("{not json")
    assert cached_result("t", "d" * 64, compute) == {"v": 1} and len(calls) == 2
    assert json.loads(entry.read_text()) == {"v": 1}  # and rewritten


def test_off_and_values_json_cannot_hold(cache, monkeypatch):
    compute, calls = _counting({"v": math.nan})
    assert math.isnan(cached_result("t", "e" * 64, compute)["v"])
    assert math.isnan(cached_result("t", "e" * 64, compute)["v"]) and len(calls) == 2  # never cached
    monkeypatch.setenv("MASCOT_NO_CACHE", "1")
    compute, calls = _counting({"v": 2})
    cached_result("t", "f" * 64, compute)
    cached_result("t", "f" * 64, compute)
    assert len(calls) == 2 and not (cache / "results" / "t").exists()


def test_the_fingerprint_follows_the_libraries_and_the_sources(monkeypatch, tmp_path):
    base = tool_fingerprint()
    assert base == tool_fingerprint() and len(base) == 64
    real = result_cache.md.version
    monkeypatch.setattr(result_cache.md, "version", lambda name: "0.0" if name == "cvxpy" else real(name))
    tool_fingerprint.cache_clear()
    try:
        assert tool_fingerprint() != base  # an upgraded solver: a new key
    finally:
        monkeypatch.setattr(result_cache.md, "version", real)
        tool_fingerprint.cache_clear()
    assert tool_fingerprint() == base
    # the sources: a layer folder with one more file is another fingerprint
    import importlib.util

    spec = importlib.util.find_spec("mascot.kernel")
    folder = tmp_path / "kernel"
    folder.mkdir()
    for p in __import__("pathlib").Path(spec.submodule_search_locations[0]).glob("*.py"):
        (folder / p.name).write_bytes(p.read_bytes())
    (folder / "extra.py").write_text("x = 1\n")

    class Spec:
        submodule_search_locations = [str(folder)]

    original = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: Spec() if name == "mascot.kernel" else original(name))
    tool_fingerprint.cache_clear()
    try:
        assert tool_fingerprint() != base
    finally:
        monkeypatch.setattr(importlib.util, "find_spec", original)
        tool_fingerprint.cache_clear()
