"""Figures drawn one job at a time, in another order, are the bytes of the figures drawn in one call.

``mascot simulate`` and ``mascot report`` share their figures out between two processes
(``mascot.figure_process.FigureProcess.offer``): a figure may be drawn in either, after any other.
Reference: every figure drawn in one call (``write_figures`` / ``report_figures`` without ``only``) in a
fresh ``python`` process; the split drawing runs in another fresh process, last figure first.
"""

from __future__ import annotations

import pytest

from _fresh_figures import draw_fresh

SCRIPT = """
import sys
from pathlib import Path
from mascot.design.loader import load_design
from mascot.reports import paper_figures, small_multiples
from mascot.simulate.backends import simulate_design

out, mode = Path(sys.argv[1]), sys.argv[2]
design = load_design(None)
with_obs = simulate_design(design, t_final=0.05, backend="python").result
without = simulate_design(design, observer=False, t_final=0.05, backend="python").result
simulate_args = dict(comparison=without, title="split test", model=design.system.model, window=(0.04, 0.05))
report_args = dict(model=design.system.model, window=(0.04, 0.05), bands={"tracking": 0.01})
(out / "report").mkdir()
if mode == "whole":
    paper_figures.write_figures(out, with_obs, **simulate_args)
    small_multiples.report_figures(out / "report", with_obs, without, **report_args)
else:
    for name in reversed(paper_figures.FIGURES):
        paper_figures.write_figures(out, with_obs, only=(name,), **simulate_args)
    for name in reversed(small_multiples.REPORT_FIGURES):
        small_multiples.report_figures(out / "report", with_obs, without, only=(name,), **report_args)
"""


def test_figures_drawn_one_at_a_time_are_the_same_bytes(tmp_path) -> None:
    files = draw_fresh(SCRIPT, tmp_path, ("whole", "split"))
    assert sorted(files["whole"]) == ["compare_consensus.png", "compare_tracking.png", "consensus_error.png",
                                      "control_input.png", "outputs.png", "report/errors.png",
                                      "report/observer.png", "report/overview.png", "tracking_error.png"]
    assert files["split"] == files["whole"]


def test_an_unknown_figure_is_refused() -> None:
    from mascot.reports.paper_figures import write_figures
    from mascot.reports.small_multiples import report_figures

    with pytest.raises(ValueError, match="unknown figures \\['overview'\\]"):
        write_figures(".", None, title="t", only=("overview",))
    with pytest.raises(ValueError, match="unknown figures \\['outputs'\\]"):
        report_figures(".", None, only=("outputs",))
