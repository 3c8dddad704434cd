"""The report's layout (issue 16): math typeset as math, the verdict on page 1, the page budget,
the Gains table of a per-subsystem design, the PDF's date.

The paper report is rendered once (about 25 s). The per-subsystem design is written by
``mascot synth --gains`` (its constants are read back from that file with tomllib, independently
of the report code, and looked up in the PDF's text).
"""

from __future__ import annotations

import datetime as dt
import os
import re
import tomllib
import unicodedata
from pathlib import Path

import pytest

from _cli import run_mascot
from _paths import DESIGNS

pypdf = pytest.importorskip("pypdf")

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]  # the paper's full report: about 25 s

#: The page budget of the paper example (issue 16).
MAX_PAGES = 10


def run(*args: str, env: dict | None = None):
    return run_mascot(*args, env=env)


def pages(path: Path) -> list[str]:
    reader = pypdf.PdfReader(str(path))
    return [unicodedata.normalize("NFKC", p.extract_text()) for p in reader.pages]


@pytest.fixture(scope="module")
def paper(paper_report) -> Path:
    return paper_report


@pytest.mark.slow
def test_no_raw_pseudo_tex_in_the_text(paper):
    text = "\n".join(pages(paper))
    for raw in ("_{", "^{", "`", "<=", ">="):
        assert raw not in text, raw
    # identifiers the old report printed raw (sections 5 and 10)
    for raw in ("K_i^2", "Upsilon_i^1", "Q_i^q", "/a_max", "λ_min/", "qℓ}"):
        assert raw not in text, raw
    assert "FAIL rigorous" not in text and "<= 0" not in text  # the old run-on sentences


def test_page_budget_and_verdict_on_page_one(paper):
    text = pages(paper)
    assert len(text) <= MAX_PAGES, len(text)
    first = " ".join(text[0].split())
    assert "Verdict: NOT FEASIBLE" in first
    assert "−1399" in first and "network" in first  # the printed κ and its binding term
    assert "−2799.8" in first  # the rigorous rate
    # every claim of the design has its line on page 1, with its answer
    for claim in ("lambda_max_delta", "C1_holds", "tracking_error_percent (as-printed)",
                  "consensus_error_percent (tracking)", "network_only_error_percent (tracking)"):
        assert claim in first, claim
    assert first.count("disagrees") >= 1 and "agrees" in first
    # the fix for the rate the verdict rests on (README: synth --gains --rigorous, leakage λ 2 → 341)
    assert "synth --gains --rigorous" in first and "2 → 341" in first


def test_no_number_split_from_its_unit(paper):
    text = "\n".join(pages(paper))
    assert not re.search(r"\d\n%", text)


@pytest.mark.subprocess
@pytest.mark.slow
def test_gains_table_shows_per_subsystem_constants(tmp_path):
    fixed = tmp_path / "fixed.toml"
    p = run("synth", "--gains", "-o", str(fixed))
    assert p.returncode in (0, 1), p.stderr
    analysis = tomllib.loads(fixed.read_text())["analysis"]
    assert analysis["a"][0] != analysis["a"][1]  # a per-subsystem design
    out = tmp_path / "fixed.pdf"
    p = run("report", str(fixed), "-o", str(out), "--no-simulate")
    assert p.returncode == 0, p.stderr
    assert "--no-simulate" in " ".join(pages(out)).replace("\n", " ")  # the section says why it is missing
    text = "".join(" ".join(pages(out)[1:3]).replace("\u2212", "-").split())  # math extracts without spaces
    table = text.split("constantsoftheproof")[1]
    for q, (a, b, pi) in enumerate(zip(analysis["a"], analysis["b"], analysis["pi"]), 1):
        row = f"q={q}:a={a:.6g},b={b:.6g},π={pi:.6g}"
        assert row in table, row
    assert "Q=" in table and f"{analysis['Q'][0][0]:.4g}" in table  # Q as it is, not I


def _creation_year(path: Path) -> int:
    stamp = pypdf.PdfReader(str(path)).metadata["/CreationDate"]
    return int(stamp[2:6])


@pytest.mark.subprocess
@pytest.mark.slow
def test_creation_date_is_today_or_source_date_epoch(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "SOURCE_DATE_EPOCH"}
    small = str(DESIGNS / "region_scalar.toml")  # a report of about 3 s: the date does not depend on the design
    now = run("report", small, "-o", str(tmp_path / "now.pdf"), "--no-simulate", env=env)
    assert now.returncode == 0, now.stderr
    assert _creation_year(tmp_path / "now.pdf") == dt.datetime.now(dt.timezone.utc).year
    fixed = run("report", small, "-o", str(tmp_path / "fixed.pdf"), "--no-simulate",
                env={**env, "SOURCE_DATE_EPOCH": "1700000000"})
    assert fixed.returncode == 0, fixed.stderr
    assert pypdf.PdfReader(str(tmp_path / "fixed.pdf")).metadata["/CreationDate"].startswith("D:20231114")
