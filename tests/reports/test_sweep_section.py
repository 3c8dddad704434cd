"""Tests of the report's Sweep section (reports/sweep_section.py) and `mascot report --sweep`.

Two inputs: a 2 x 2 check-only grid run by the real `run_sweep` (serial), whose numbers
are compared with the file read independently through pyarrow, and a hand-written CSV
whose summary numbers are derived by hand below.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
from pathlib import Path

import pytest

from mascot.kernel.errors import UsageError
from mascot.reports.mathfmt import num
from mascot.reports.sweep_section import read_results, summarise, sweep_section
from mascot.sweep import run_sweep
from mascot.sweep.results import RESULT_COLUMNS, write_results

GRID = """
name = "report-grid"
[[vary]]
key = "network.leakage"
values = [1.0, 40.0]
[[vary]]
key = "network.learning_gain"
values = [10.0, 100.0]
[run]
what = "check"
"""

#: A results file written before the verdict and rigorous columns existed: it is still read (those empty).
HEADER = ["network.leakage", "label",
          *(c for c in RESULT_COLUMNS if c not in ("verdict", "kappa_rigorous", "binding_rigorous"))]
#: Five cases: 1 and 5 feasible, 3 diverged, 4 invalid (failed: no κ, no metrics).
HAND = [
    [1.0, '"a"', 1, True, 0.5, "k (agent 1)", 2.0, 1.0, False, "python", 0.1, "", "h1"],
    [2.0, '"b"', 2, False, -3.0, "network (agent 2, q = 1)", 4.0, 3.0, False, "python", 0.1, "", "h2"],
    [3.0, '"a"', 3, False, -1.0, "observer (agent 1, q = 2)", 10.0, 5.0, True, "python", 0.1,
     "diverged: state exceeded 1e6 at t = 0.1", "h3"],
    [-1.0, '"b"', 4, "", "", "", "", "", "", "", 0.0, "DesignError: network.leakage: must be > 0, found -1", "h4"],
    [5.0, '"c"', 5, True, 2.0, "k (agent 1)", 6.0, 7.0, False, "python", 0.1, "", "h5"],
]


@pytest.fixture(scope="module")
def grid(tmp_path_factory) -> Path:
    """The results of the 2 x 2 grid over the embedded paper example (about 1 s)."""
    folder = tmp_path_factory.mktemp("grid")
    (folder / "s.toml").write_text(GRID)
    summary = run_sweep(folder / "s.toml", folder / "r.parquet", serial=True)
    assert summary["cases"] == 4 and summary["figure"]
    return folder / "r.parquet"


def _hand_csv(path: Path) -> Path:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(HEADER)
        w.writerows(HAND)
    return path


def test_hand_written_csv_summary(tmp_path):
    table = read_results(_hand_csv(tmp_path / "hand.csv"))
    assert table.keys == ("network.leakage", "label")
    assert [r["case"] for r in table.rows] == [1, 2, 3, 4, 5]
    assert table.rows[3]["feasible"] is None and table.rows[3]["kappa"] is None and table.rows[0]["feasible"] is True
    s = summarise(table)
    # By hand from HAND: 5 cases; feasible 1 and 5; diverged 3; failed 4 (its error is not a divergence).
    assert (s["cases"], s["feasible"], s["diverged"], s["failed"], s["failed_cases"]) == (5, 2, 1, 1, [4])
    # leakage −1 … 5 over 5 distinct values; label: "a", "b", "c" (text, 3 distinct).
    assert s["keys"] == [{"key": "network.leakage", "numeric": True, "distinct": 5, "min": -1.0, "max": 5.0},
                         {"key": "label", "numeric": False, "distinct": 3, "min": None, "max": None}]
    # κ over cases 1, 2, 3, 5 = sorted [−3, −1, 0.5, 2]: median (−1 + 0.5)/2 = −0.25.
    assert s["kappa"] == pytest.approx({"count": 4, "min": -3.0, "median": -0.25, "p95": 1.775, "max": 2.0})
    # tracking sorted [2, 4, 6, 10]: median 5; 95th percentile at rank 0.95·3 = 2.85: 6 + 0.85·(10 − 6) = 9.4.
    assert s["tracking_error_percent"] == pytest.approx({"count": 4, "min": 2.0, "median": 5.0, "p95": 9.4,
                                                         "max": 10.0})
    # consensus sorted [1, 3, 5, 7]: median 4; 95th percentile 5 + 0.85·(7 − 5) = 6.7.
    assert s["consensus_error_percent"] == pytest.approx({"count": 4, "min": 1.0, "median": 4.0, "p95": 6.7,
                                                          "max": 7.0})

    sec = sweep_section(table, tmp_path)
    st = sec["stats"]
    assert st["kappa"] == {"count": 4, "min": num(-3.0), "median": num(-0.25), "p95": num(1.775), "max": num(2.0)}
    assert st["tracking_error_percent"]["p95"] == "9.4" and st["consensus_error_percent"]["median"] == "4"
    assert st["keys"][0]["min"] == "−1"  # a real minus sign
    for text in ("5 cases", "2 feasible", "1 diverged", "1 failed", "from −1 to 5;",
                 "label (3 distinct values)", "min −3, median −0.25, max 2", "95th percentile 9.4 %",
                 "Failed: case 4 (case 4: DesignError: network.leakage"):
        assert text in sec["summary"], text
    assert "5 distinct values" not in sec["summary"]  # every case its own value: no count
    assert sec["figure"] is None  # no hand.png beside the file
    # Simulated sweep: diverged case 3 first, then tracking error 6, 4, 2; case 4 (no metrics) is not ranked.
    worst = sec["worst"]
    width = len(worst["header"])
    # key columns may wrap after a dot (a zero-width space)
    assert worst["header"] == ["case", "network.\u200bleakage", "label", "feasible", "κ", "tracking, % of A",
                               "consensus, % of A", "error"]
    assert [worst["cells"][i] for i in range(0, len(worst["cells"]), width)] == ["3", "5", "2", "1"]
    assert worst["cells"][1:width] == ["3", '"a"', "no", "−1", "10", "5", "diverged: state exceeded 1e6 at t = 0.1"]


def test_real_sweep_section_agrees_with_the_file(grid, tmp_path):
    import pyarrow.parquet as pq

    rows = pq.read_table(grid).to_pylist()
    table = read_results(grid)
    assert table.keys == ("network.leakage", "network.learning_gain") and len(table.rows) == 4
    s = summarise(table)
    kappas = sorted(r["kappa"] for r in rows)
    assert s["cases"] == 4 and s["feasible"] == sum(r["feasible"] for r in rows) and s["failed"] == 0
    assert s["kappa"]["min"] == kappas[0] and s["kappa"]["max"] == kappas[-1]
    assert s["kappa"]["median"] == pytest.approx((kappas[1] + kappas[2]) / 2)
    assert s["keys"][0] == {"key": "network.leakage", "numeric": True, "distinct": 2, "min": 1.0, "max": 40.0}
    assert s["tracking_error_percent"] is None  # check only

    sec = sweep_section(table, tmp_path, index=2)
    assert sec["figure"] == "sweep2" and (tmp_path / "sweep2.png").read_bytes() == grid.with_suffix(".png").read_bytes()
    assert "No case has simulation metrics" in sec["summary"]
    width = len(sec["worst"]["header"])
    assert "tracking, % of A" not in sec["worst"]["header"]
    assert [sec["worst"]["cells"][i + 4] for i in range(0, 4 * width, width)] == [num(k) for k in kappas]

    # The same rows written as CSV by the sweep's own writer read back equal.
    write_results(rows, tmp_path / "r.csv")
    assert read_results(tmp_path / "r.csv").rows == table.rows


def _bad_files(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    no_kappa = tmp_path / "no_kappa.csv"
    no_kappa.write_text("network.leakage,case,feasible\n1.0,1,True\n")
    no_feasible = tmp_path / "no_feasible.parquet"
    pq.write_table(pa.table({"case": [1], "kappa": [1.0]}), no_feasible)
    garbage = tmp_path / "garbage.parquet"
    garbage.write_text("not parquet")
    maybe = tmp_path / "maybe.csv"
    maybe.write_text("case,feasible,kappa\n1,maybe,1.0\n")
    word = tmp_path / "word.csv"
    word.write_text("case,feasible,kappa\n1,True,big\n")
    (tmp_path / "folder.csv").mkdir()
    return {
        "missing": (tmp_path / "nope.parquet", "no such file"),
        "extension": (tmp_path / "r.xlsx", "unknown extension '.xlsx'"),
        "no kappa": (no_kappa, "missing column(s) kappa"),
        "no feasible": (no_feasible, "missing column(s) feasible"),
        "not parquet": (garbage, "cannot read it as Parquet"),
        "bad boolean": (maybe, "line 2, column feasible: expected True or False, found 'maybe'"),
        "bad number": (word, "line 2, column kappa: expected a number, found 'big'"),
        "directory": (tmp_path / "folder.csv", "not a file"),
    }


def test_bad_inputs_are_one_line_errors_naming_the_option(tmp_path):
    for name, (path, fragment) in _bad_files(tmp_path).items():
        with pytest.raises(UsageError) as err:
            read_results(path)
        msg = str(err.value)
        assert msg.startswith("--sweep: ") and fragment in msg and "\n" not in msg, (name, msg)


@pytest.mark.subprocess
@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="pdftotext (poppler-utils) not installed")
def test_report_with_a_sweep_end_to_end(grid, tmp_path):
    from typer.testing import CliRunner

    from mascot.cli import app

    out = tmp_path / "out.pdf"
    result = CliRunner().invoke(app, ["report", "--no-simulate", "--sweep", str(grid), "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = subprocess.run(["pdftotext", str(out), "-"], capture_output=True, text=True, check=True).stdout
    text = " ".join(text.split())
    assert "Sweep" in text and "hold 4 case(s)" in text and "The summary figure of r.parquet" in text
    assert "The 4 case(s) with the smallest κ as printed" in text


def test_report_bad_sweep_exits_2_before_writing(tmp_path, capsys):
    from mascot.cli import main

    bad = tmp_path / "r.csv"
    bad.write_text("case,kappa\n1,1.0\n")
    out = tmp_path / "out.pdf"
    with pytest.raises(SystemExit) as ex:
        main(["report", "--no-simulate", "--sweep", str(bad), "-o", str(out)])
    err = capsys.readouterr().err
    assert ex.value.code == 2 and err.count("\n") == 1 and "--sweep" in err and "feasible" in err
    assert not out.exists()
