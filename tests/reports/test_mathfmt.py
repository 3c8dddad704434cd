"""The report's house style (reports/mathfmt.py, docs/report-style.md): each rule on hand-written text."""

from __future__ import annotations

import pytest

from mascot.reports.mathfmt import house_style, num, num_column, prose, sentence


@pytest.mark.parametrize("text, styled", [
    ("M = 2.234e+08", "M = 2.234 × 10⁸"),
    ("tolerance 1e-12 and 1.12e-15", "tolerance 10⁻¹² and 1.12 × 10⁻¹⁵"),
    ("κ = -2799.8, (-1.01, x[-1]", "κ = −2799.8, (−1.01, x[−1]"),
    ("|C - CasADi|", "|C − CasADi|"),
    ("Q = I (6 x 6), kappa and pi", "Q = I (6 × 6), κ and π"),
    # left alone: dates, ranges of agents, option names, attribute names, words that contain a Greek name
    ("2026-12-18, agents 1-4, --pi-max, analysis.pi, spin, kappas", "2026-12-18, agents 1-4, --pi-max, analysis.pi, "
                                                                     "spin, kappas"),
])
def test_house_style(text, styled):
    assert house_style(text) == styled


def test_code_spans_keep_their_text():
    segs = prose("run `mascot refute --seed -1` with kappa -1")
    assert {"c": "mascot refute --seed -1"} in segs
    assert "".join(s.get("t", "") for s in segs).endswith("with κ −1")


def test_sentences_and_numbers():
    assert sentence("terms ≤ 0: observer") == "Terms ≤ 0: observer."
    assert sentence("Done.") == "Done."
    assert num(-1399.0) == "−1399" and num(2.234e8, 4) == "2.234 × 10⁸"
    # one notation per column: all plain, or all m × 10ⁿ once one value needs it
    assert num_column([100.0, 7.066e-5]) == ["1 × 10²", "7.066 × 10⁻⁵"]
    assert num_column([100.0, 3.5]) == ["100", "3.5"]
