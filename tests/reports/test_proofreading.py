"""The report proofread by a program (issue 29): the house style of docs/report-style.md on three reports.

The paper's report (the embedded Section IV example), the report of a design whose simulation
diverges (tests/data/designs/path5_diverges.toml, at t ≈ 0.042 s) and a report with a sweep
(tests/data/designs/region_scalar.toml with a 4-case Monte Carlo sweep of its own) are rendered
as a user renders them and read back with pypdf. Every rule is checked on the extracted text,
independently of the code that formats it: no e-notation, no ASCII hyphen as a minus sign, no
Greek letter spelled out, no number of 10 or more digits, no table that is only its header, no
heading at the foot of a page, every figure referred to in the text, the paper's figure numbers
only as "the paper's Fig. N"; and for the divergent design, "diverged at t = …" with the agent
and signal wherever its numbers would stand.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

import pytest

from _cli import run_mascot
from _paths import DESIGNS

pypdf = pytest.importorskip("pypdf")

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

SWEEP = """
name = "proofread-mc"
base = "{base}"
mode = "monte-carlo"
samples = 4
seed = 3
[[vary]]
key = "agents_default.initial_state[1]"
uniform = {{ low = 0.1, high = 0.5 }}
[run]
what = "simulate"
t_final = 1.0
backend = "python"
"""


def _pages(path: Path) -> list[str]:
    return [unicodedata.normalize("NFKC", p.extract_text()) for p in pypdf.PdfReader(str(path)).pages]


def _report_of(tmp_path_factory, name: str, design: str) -> Path:
    """``mascot report`` of a test design into a fresh folder: the PDF's path."""
    out = tmp_path_factory.mktemp(name) / f"{name}.pdf"
    p = run_mascot("report", str(DESIGNS / design), "-o", str(out), "-q")
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="module")
def diverging(tmp_path_factory) -> Path:
    return _report_of(tmp_path_factory, "diverging", "path5_diverges.toml")


@pytest.fixture(scope="module")
def with_sweep(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("sweep")
    spec = work / "mc.toml"
    spec.write_text(SWEEP.format(base=(DESIGNS / "region_scalar.toml").as_posix()))
    p = run_mascot("sweep", str(spec), "-o", str(work / "mc.parquet"), "--serial")
    assert p.returncode == 0, p.stderr
    out = work / "with_sweep.pdf"
    p = run_mascot("report", str(DESIGNS / "region_scalar.toml"), "-o", str(out), "-q",
                   "--sweep", str(work / "mc.parquet"))
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="module")
def directed(tmp_path_factory) -> Path:
    """A certified directed chain (docs/check.md §1b, §4f): no printed κ, the digraph's rate entries, arrows."""
    return _report_of(tmp_path_factory, "directed", "directed_chain3.toml")


@pytest.fixture(scope="module", params=["paper", "diverging", "with_sweep", "directed"])
def report(request) -> list[str]:
    name = {"paper": "paper_report"}.get(request.param, request.param)
    return _pages(request.getfixturevalue(name))


def _prose(pages: list[str]) -> str:
    """The text without the hashes (SHA-256 prefixes hold digit–e–digit runs) and file paths."""
    text = "\n".join(pages)
    text = re.sub(r"\b[0-9a-f]{12,64}\b", " ", text)
    return re.sub(r"\S*/\S*", " ", text)


def test_no_e_notation(report):
    found = re.findall(r"(?<![\w.])\d+(?:\.\d+)?[eE][+−-]?\d+\b", _prose(report))
    assert not found, found[:5]


def test_no_ascii_hyphen_as_a_minus_sign(report):
    found = re.findall(r"(?:^|[\s(=\[,;:≤≥<>])-\.?\d[\d.]*", _prose(report), flags=re.M)
    assert not found, found[:5]


def test_no_greek_letter_spelled_out(report):
    found = re.findall(r"(?<![\w.\[`])(kappa|pi|lambda|Gamma|Upsilon)(?![\w.\]`])", _prose(report))
    assert not found, found[:5]


def test_no_number_of_ten_or_more_digits(report):
    text = _prose(report)
    found = re.findall(r"\d{10,}", text) + re.findall(r"\d\.\d{9,}", text)
    assert not found, found[:5]


def test_no_heading_at_the_foot_of_a_page(report):
    for k, page in enumerate(report, start=1):
        lines = [ln.strip() for ln in page.splitlines() if ln.strip()]
        if lines and lines[-1].isdigit():
            lines = lines[:-1]  # the page number
        last = lines[-1] if lines else ""
        assert not re.fullmatch(r"(\d+|A)(\.\d+)*\.? [A-Z][^.]{0,60}", last), (k, last)
        assert not last.endswith(":"), (k, last)  # a sentence that introduces a table stays with it


def test_every_figure_is_referred_to(report):
    text = " ".join(" ".join(report).split())
    captions = set(re.findall(r"Figure (\d+):", text))
    for n in captions:
        assert re.search(rf"Figure {n}(?!\d|:)", text), f"Figure {n} is never referred to"


def test_paper_figures_only_as_the_papers(report):
    text = " ".join(" ".join(report).split())
    for m in re.finditer(r"Figs?\. \d", text):
        before = text[max(0, m.start() - 12):m.start()]
        assert "paper's" in before or "its " in before, text[max(0, m.start() - 40):m.end() + 10]


def test_no_table_that_is_only_its_header(diverging):
    first = " ".join(_pages(diverging)[0].split())
    assert "The design states no claims" in first
    assert "claim meaning claimed computed" not in first


def test_a_divergent_run_says_where_it_diverged(diverging):
    pages = [" ".join(p.split()) for p in _pages(diverging)]
    first = pages[0]
    # page 1: "diverged at t = 0.042 s (agent 5, x³[0])" instead of a final error
    assert re.search(r"diverged at t = 0\.04\d* s \(agent \d, ", first), first
    assert "diverged of the leader" not in first
    text = " ".join(pages)
    assert "over within about" not in text  # no caption asserts a settling the run does not have
    assert "w[" not in text.replace("(w[", "")  # a state is named by agent and signal, its index only beside
    # the brief table: no final-window percentage for a run that has no final window
    brief = text.split("the largest over the agents:")[1][:400]
    table = brief.split("Variant")[0]
    assert "diverged at t =" in table and not re.search(r"(?<![.\d])\d{3,}(?![.\d])", table), table


def test_a_directed_report_lists_the_rate_entries(directed):
    """The Theorem 1 table of a digraph has rows (no printed κ to pair them with): its entries and the coupling."""
    text = " ".join(" ".join(_pages(directed)).split())
    assert "The directed graph" in text and "Lemma 4: the graph" not in text
    head = text.index("term formula agents, q printed rigorous both > 0")
    rows = text[head:head + 800]
    assert "consensus" in rows and "coupling" in rows, rows
    assert "Condition C1 and the printed κ need" in text
