"""Tests of `mascot report`: the PDF exists, reads back, and states the computed numbers.

The numbers asserted come from `mascot check --json` run in the same test (the report
must agree with the checker) and, for the paper, from the hand derivations of
tests/verify/test_check.py (λ_max(Δ) = 5.78339, κ = −1399).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from _paths import DESIGNS

pypdf = pytest.importorskip("pypdf")



def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=900)


def pdf_text(path: Path) -> str:
    reader = pypdf.PdfReader(str(path))
    return "\n".join(page.extract_text() for page in reader.pages)


@pytest.mark.subprocess
@pytest.mark.slow
def test_paper_report_states_the_computed_numbers(paper_report):
    """The session's paper report (tests/reports/conftest.py) against `mascot check --json`; the --no-simulate
    path is rendered by tests/reports/test_layout.py's per-subsystem report."""
    text = pdf_text(paper_report)
    check = json.loads(run("check", "--json").stdout)
    for section in ("The system", "Lemma 4", "Observers", "Theorem 1", "Synthesis", "Claims audit", "Simulation",
                    "Generated code", "Assumptions"):
        assert section in text, section
    flat = " ".join(text.split())
    assert "Verdict: NOT FEASIBLE. Neither the printed κ of (77) nor the rate" in flat  # the verdict's meaning
    assert f"{check['lemma4']['lambda_max_delta']:.6g}" in text  # 5.78339
    assert "−1399" in text and check["kappa"] == -1399.0
    assert "4.4142" in text and "disagrees" in text  # the paper's λ_max(Δ) claim
    assert "of (19) is not given" in text  # the design's ASSUMPTION comments are listed (Υ typeset as math)
    assert check["design"] in text


@pytest.mark.subprocess
@pytest.mark.slow
def test_report_beyond_the_paper_with_simulation(tmp_path):
    out = tmp_path / "scalar.pdf"
    p = run("report", str(DESIGNS / "feasible_scalar.toml"), "-o", str(out))
    assert p.returncode == 0, p.stderr
    text = pdf_text(out)
    check = json.loads(run("check", str(DESIGNS / "feasible_scalar.toml"), "--json").stdout)
    text = " ".join(text.split())  # the verdict paragraph is set in a box: a phrase may wrap
    assert check["feasible"] and f"Verdict: {check['verdict'].upper()}" in text
    assert f"{check['kappa']:.6g}" in text  # 0.49975
    assert "Lyapunov audit" in text and "the paper's Fig. 3" in text
    assert "M = 57" in text  # the design bounds its constants: M of (77), hand-derived in test_check.py
    # condensed (issue 16): Figs. 3 + 6, Figs. 4 + 5, the observer difference (Figs. 8-15), the Lyapunov audit
    assert text.replace("\xa0", " ").count("Figure ") >= 3 + 1 and "Figs. 8–15" in text


@pytest.mark.subprocess
def test_bad_design_gives_exit_2_and_no_pdf(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((DESIGNS / "feasible_scalar.toml").read_text().replace("pinning = [1, 0, 0]", "pinning = [0, 0, 0]"))
    out = tmp_path / "bad.pdf"
    p = run("report", str(bad), "-o", str(out))
    assert p.returncode == 2 and "graph.pinning" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob("*.partial"))


#: A design whose report takes about 3 s (the paper's about 15 s: its synthesis section searches the gains):
#: what the next tests check does not depend on the design.
SMALL = str(DESIGNS / "region_scalar.toml")


@pytest.mark.subprocess
@pytest.mark.slow
def test_existing_pdf_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "keep.pdf"
    out.write_bytes(b"mine")
    p = run("report", SMALL, "-o", str(out), "--no-simulate")
    assert p.returncode == 2 and "--force" in p.stderr
    assert out.read_bytes() == b"mine"
    p = run("report", SMALL, "-o", str(out), "--no-simulate", "--force")
    assert p.returncode == 0 and out.read_bytes().startswith(b"%PDF")


@pytest.mark.subprocess
@pytest.mark.slow
def test_report_is_deterministic(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    a, b = tmp_path / "a.pdf", tmp_path / "b.pdf"
    for out in (a, b):
        p = subprocess.run([sys.executable, "-m", "mascot", "report", SMALL, "-o", str(out), "--no-simulate"],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
    assert pdf_text(a) == pdf_text(b)
    assert "2023-11-14" in pdf_text(a)  # the date comes from SOURCE_DATE_EPOCH


def test_a_malformed_source_date_epoch_is_refused_not_ignored(monkeypatch):
    """The reproducible-builds rule: a malformed SOURCE_DATE_EPOCH fails (exit 2), it is not replaced by now."""
    from mascot.kernel.errors import UsageError
    from mascot.reports.pdf import MAX_EPOCH, report_date, report_timestamp

    for bad in ("²", "１７", "1e9", "-5", "12 34", str(MAX_EPOCH + 1), "9" * 5000):
        monkeypatch.setenv("SOURCE_DATE_EPOCH", bad)
        with pytest.raises(UsageError) as info:
            report_timestamp()
        assert info.value.option == "SOURCE_DATE_EPOCH" and "\n" not in str(info.value)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", f" {MAX_EPOCH} ")
    assert report_timestamp() == MAX_EPOCH and report_date() == "9999-12-31"
