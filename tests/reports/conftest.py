"""The rendered reports the layout and proofreading tests read (each rendered once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from _cli import run_mascot


@pytest.fixture(scope="session")
def paper_report(tmp_path_factory) -> Path:
    """The report of the embedded Section IV example (about 25 s)."""
    out = tmp_path_factory.mktemp("paper") / "paper.pdf"
    p = run_mascot("report", "-o", str(out))
    assert p.returncode == 0, p.stderr
    return out
