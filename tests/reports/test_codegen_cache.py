"""The report's generated-code section is computed once per design text, tool and build (issue 32).

The validation itself (tests/deploy, tests/codegen) is replaced here by a counting stand-in:
what is tested is when it runs. The key is the design's text, the tool and the build folder
(structure, compiler, flags); a section served from the cache says so.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import mascot.codegen.toolchain as toolchain
import mascot.reports.codegen_section as section
import mascot.simulate.compiled.build_cache as build_cache
from mascot.design.loader import load_design, loads_design


@pytest.fixture
def counted(monkeypatch, tmp_path):
    monkeypatch.setenv("MASCOT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("MASCOT_NO_CACHE", raising=False)
    calls: list[str] = []
    build = {"name": "c-aaaa"}
    monkeypatch.setattr(toolchain, "have_compiler", lambda: True)
    monkeypatch.setattr(build_cache, "cached_build", lambda design, **kw: Path(build["name"]))
    monkeypatch.setattr(section, "report_section", lambda design: calls.append(design.text_sha256) or
                        {"text": f"validated {len(calls)}", "controller_max": 1e-15, "simulation_max": 2e-15})
    return calls, build


def test_the_section_is_validated_once_per_design_tool_and_build(counted, monkeypatch):
    calls, build = counted
    paper = load_design(None)
    first = section.cached_report_section(paper)
    assert len(calls) == 1 and first["text"] == "validated 1"  # computed: no cache sentence
    again = section.cached_report_section(paper)
    assert len(calls) == 1 and again["text"].startswith("validated 1 These figures were computed by an earlier")
    assert again["controller_max"] == first["controller_max"]
    other = loads_design(paper.text.replace('name = "', 'name = "other-', 1))
    assert other.text_sha256 != paper.text_sha256
    assert section.cached_report_section(other)["text"] == "validated 2"  # another text: validated again
    build["name"] = "c-bbbb"  # another compiler or flags: another build folder
    assert section.cached_report_section(paper)["text"] == "validated 3"
    monkeypatch.setenv("MASCOT_NO_CACHE", "1")
    assert section.cached_report_section(paper)["text"] == "validated 4" and len(calls) == 4
