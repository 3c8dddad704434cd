"""``mascot simulate`` on a generated 200-agent ring: bounded outputs, summary statistics from every sample.

The design is ``examples/uav_ring1000.toml`` with 200 agents and a 0.03 s horizon (CasADi
RK4 at its step 1e-4, float64 trajectories). The reference statistics are computed here
from ``trajectory.npz`` with the final window of docs/simulation.md (the last 25 % of the
horizon) and order statistics interpolated by hand (the definition of numpy's "linear"
percentile, not a call to it), and compared with ``metrics.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mascot.cli import main
from _paths import ROOT

RING = ROOT / "examples" / "uav_ring1000.toml"

pytestmark = pytest.mark.slow  # 1000 agents: the module's run takes about 6 s


def _percentile(values: np.ndarray, p: float) -> float:
    """The p-th percentile with linear interpolation between order statistics (rank p/100 (n − 1))."""
    v = np.sort(values)
    r = p / 100 * (v.size - 1)
    lo = int(np.floor(r))
    hi = min(lo + 1, v.size - 1)
    return float(v[lo] + (r - lo) * (v[hi] - v[lo]))


@pytest.fixture(scope="module")
def ring200(tmp_path_factory):
    d = tmp_path_factory.mktemp("ring200")
    text = RING.read_text().replace("agents = 1000", "agents = 200").replace('name = "uav-ring-1000"',
                                                                         'name = "uav-ring-200"')
    assert "agents = 200" in text
    design = d / "ring200.toml"
    design.write_text(text)
    out = d / "run"
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(design), "--backend", "python", "--t-final", "0.03", "--no-lyapunov",
              "--full-trajectory", "--out", str(out), "--quiet", "--json"])
    assert exc.value.code == 0
    return out


@pytest.mark.slow
def test_simulate_writes_a_bounded_number_of_files(ring200):
    names = sorted(p.name for p in ring200.iterdir())
    assert len(names) <= 12, names  # not one figure per agent
    assert "agents_summary.png" in names and "compare_tracking.png" in names
    doc = json.loads((ring200 / "metrics.json").read_text())
    shown = [a["agent"] for a in doc["figure_agents"]]
    assert 1 <= len(shown) <= 5 and 1 in shown  # agent 1 is the only pinned agent of the ring


def test_summary_statistics_equal_those_of_the_full_trajectory(ring200):
    doc = json.loads((ring200 / "metrics.json").read_text())
    with np.load(ring200 / "trajectory.npz") as z:
        t, y, yd, z1 = z["t"], z["y"], z["yd"], z["z1"]
    assert y.dtype == np.float64 and y.shape[1] == 200
    start = t[-1] - 0.25 * (t[-1] - t[0])
    win = t >= start - 1e-12
    track = np.abs(y[win] - yd[win][:, None, :]).max(axis=(0, 2))
    cons = np.abs(z1[win]).max(axis=(0, 2))
    stats = doc["agent_statistics"]
    assert stats["agents"] == 200
    for key, ref in (("tracking_final", track), ("consensus_final", cons)):
        s = stats[key]
        assert s["percentiles"] == [0.0, 10.0, 50.0, 90.0, 100.0]
        assert s["values"] == pytest.approx([_percentile(ref, p) for p in s["percentiles"]], rel=1e-12, abs=1e-300)
        assert s["worst_agent"] == int(np.argmax(ref)) + 1 and s["best_agent"] == int(np.argmin(ref)) + 1
    shown = {a["agent"]: a["why"] for a in doc["figure_agents"]}
    assert "worst tracking" in shown[int(np.argmax(track)) + 1]
    assert "worst consensus" in shown[int(np.argmax(cons)) + 1]


def test_selection_rule_on_hand_made_errors():
    """Eight agents, agent 3 pinned: the worst (7 tracking, 2 consensus), best (5) and median (lower median
    of the sorted tracking errors: agent 4) are drawn, each with why."""
    from mascot.simulate.agent_selection import select_agents

    track = np.array([0.5, 0.2, 0.3, 0.4, 0.1, 0.6, 0.9, 0.7])
    cons = np.array([0.0, 0.8, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
    pin = np.zeros(8)
    pin[2] = 1.0
    got = {a.index + 1: a.why for a in select_agents(track, cons, pin)}
    assert got == {2: "worst consensus", 3: "pinned", 4: "median tracking", 5: "best tracking",
                   7: "worst tracking"}
    assert [a.index for a in select_agents(track, cons, pin, "all")] == list(range(8))
    assert len(select_agents(track[:5], cons[:5], pin[:5])) == 5  # up to five: every agent


@pytest.mark.parametrize("text, words", [("0", "agent 0 does not exist"), ("2,x", "found 'x'"),
                                         ("9", "agents 1..4")])
def test_bad_agents_option_is_one_line_exit_2(text, words, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--agents", text, "--out", "never-written"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "--agents" in err[0] and words in err[0]
    assert not Path("never-written").exists()


@pytest.mark.slow
def test_large_runs_store_the_signals_without_the_states(tmp_path, monkeypatch):
    """Above STATE_STORE_LIMIT samples × states (lowered here to 1) w is not stored unless --full-trajectory;
    y, u, z1 are, equal to those of the full file of the same run."""
    import mascot.simulate_cmd as sc

    def run(out, *extra):
        with pytest.raises(SystemExit) as exc:
            main(["simulate", "--backend", "python", "--t-final", "0.01", "--no-lyapunov", "--no-observer",
                  "--out", str(out), "--quiet", "--json", *extra])
        assert exc.value.code == 0

    run(tmp_path / "full", "--full-trajectory")
    monkeypatch.setattr(sc, "STATE_STORE_LIMIT", 1)
    run(tmp_path / "light", "--full-trajectory")
    with np.load(tmp_path / "light" / "trajectory.npz") as z:
        assert z["w"].shape[1] > 0  # --full-trajectory always stores w
    run(tmp_path / "small")
    doc = json.loads((tmp_path / "small" / "metrics.json").read_text())
    assert doc["trajectory_states"].startswith("not stored")
    with np.load(tmp_path / "small" / "trajectory.npz") as a, np.load(tmp_path / "full" / "trajectory.npz") as b:
        assert a["w"].shape == (b["t"].size, 0)
        for k in ("y", "u", "z1"):
            assert np.array_equal(a[k], b[k].astype(np.float32))
        assert json.loads(bytes(a["meta"]).decode())["states_stored"] is False


def test_the_terminal_summary_lists_the_drawn_agents_and_the_spread_of_all(ring200):
    from rich.console import Console

    from mascot.simulate_view import print_simulate

    doc = json.loads((ring200 / "metrics.json").read_text())
    con = Console(record=True, width=160, color_system=None)
    print_simulate(doc, console=con)
    text = con.export_text()
    rows = [line for line in text.splitlines() if line.startswith("│")]
    drawn = [a["agent"] for a in doc["figure_agents"]]
    assert [int(r.split("│")[1]) for r in rows] == drawn * 2  # with and without the observer, not 200 rows each
    assert text.count(f"{len(drawn)} of 200 agents: those the figures draw") == 2
    pct = np.array(doc["metrics"]["tracking_error_final_percent"])
    median = f"{_percentile(pct, 50):.4g}".replace("-", "−")
    assert f"across all 200 agents, final errors: tracking median {median} %" in text


@pytest.mark.build
def test_the_audit_of_a_run_that_stores_no_states_is_that_of_the_run_that_does(tmp_path, monkeypatch):
    """Above STATE_STORE_LIMIT (lowered to 1) the audited compiled run records w only at the audit's samples
    (``mascot_sim -a``); its Lyapunov audit must be the one of the same run holding every state."""
    import mascot.simulate_cmd as sc

    def run(out):
        with pytest.raises(SystemExit) as exc:
            main(["simulate", "--backend", "c", "--t-final", "0.3", "--out", str(out), "--quiet", "--json"])
        assert exc.value.code in (0, 1)
        return json.loads((out / "metrics.json").read_text())

    held = run(tmp_path / "held")
    monkeypatch.setattr(sc, "STATE_STORE_LIMIT", 1)
    light = run(tmp_path / "light")
    assert held["trajectory_states"] == "stored" and light["trajectory_states"].startswith("not stored")
    assert light["lyapunov"] is not None and light["lyapunov"] == held["lyapunov"]
    assert (tmp_path / "light" / "lyapunov.png").read_bytes() == (tmp_path / "held" / "lyapunov.png").read_bytes()
