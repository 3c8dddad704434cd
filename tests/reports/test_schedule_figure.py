"""The report's picture of a graph schedule (issue 30): the mode sequence and the dwell-time condition.

References: the schedules of tests/data/designs/switching_pair.toml (one link lost from 1 to 2 s: three
intervals, two graphs) and examples/switching_violates.toml (40 switches from t = 0.5 s: 41 intervals), read
off the design files; the pixels themselves are looked at by hand (docs/report-style.md), here only that a
figure is drawn and that the long table is folded.
"""

from __future__ import annotations

from mascot.design.loader import load_design
from mascot.reports.context import TOPOLOGY_ROWS, distinct_topologies
from mascot.reports.schedule_figure import draw_schedule
from mascot.verify.check import check_design
from _paths import DESIGNS, EXAMPLES


def test_the_pair_is_drawn(tmp_path):
    rep = check_design(load_design(DESIGNS / "switching_pair.toml"))
    sw = rep.switching
    assert [m for *_, m in sw.schedule] == [1, 2, 1]
    out = draw_schedule(sw, 3.0, tmp_path / "schedule.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 2000
    assert distinct_topologies(rep.topologies) is None  # 3 intervals: the full table


def test_a_long_schedule_folds_its_table():
    rep = check_design(load_design(EXAMPLES / "switching_violates.toml"))
    assert len(rep.topologies) == 41 > TOPOLOGY_ROWS
    rows = distinct_topologies(rep.topologies)
    assert sum(r["count"] for r in rows) == 41 and all(r["pd"] for r in rows)
    assert rows[0]["first"] == "0"  # the fault-free graph first
