"""``reports.paper_figures.warm_up``: the figure process's head start changes no figure.

Reference: the same figures drawn in a fresh process without the warm-up. Each drawing runs in its own
``python`` process, so neither inherits the other's matplotlib caches; the PNG files must be the same bytes.
"""

from __future__ import annotations

from _fresh_figures import draw_fresh

SCRIPT = """
import sys
from mascot.design.loader import load_design
from mascot.reports import paper_figures
from mascot.simulate.backends import simulate_design

if sys.argv[2] == "warm":
    paper_figures.warm_up()
design = load_design(None)
with_obs = simulate_design(design, t_final=0.05, backend="python").result
without = simulate_design(design, observer=False, t_final=0.05, backend="python").result
paper_figures.write_figures(sys.argv[1], with_obs, comparison=without, title="warm-up test",
                            model=design.system.model, window=(0.04, 0.05))
"""


def test_figures_drawn_after_the_warm_up_are_the_same_bytes(tmp_path) -> None:
    files = draw_fresh(SCRIPT, tmp_path, ("cold", "warm"))
    assert sorted(files["cold"]) == ["compare_consensus.png", "compare_tracking.png", "consensus_error.png",
                                     "control_input.png", "outputs.png", "tracking_error.png"]
    assert files["warm"] == files["cold"]
