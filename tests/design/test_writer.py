"""Tests of mascot/design_writer.py: edits land where mascot.design.loader reads them, the rest stays as written.

The reference for where a value lands is the loader itself (mascot.design.loader.loads_design on
the written text, compared with the values the test intends per agent, written out by
hand); the reference for "the rest stays" is the source text, line by line.
"""

from __future__ import annotations

import json
import re
import tomllib

import numpy as np
import pytest
import tomli_w

from mascot.cli import main
from mascot.design.writer import Edit, apply_edits, diff, dumps, source_document
from mascot.design.loader import loads_design
from _paths import ROOT

EXAMPLES = ROOT / "examples"
PAPER = (EXAMPLES / "jin2023_uav.toml").read_text(encoding="utf-8")
I3 = np.eye(3)


def ring(N: int, extra: str = "") -> str:
    """examples/uav_ring1000.toml with N agents ([agents_default], no [[agents]]), plus ``extra``."""
    text = (EXAMPLES / "uav_ring1000.toml").read_text(encoding="utf-8")
    assert "agents = 1000\n" in text
    return text.replace("agents = 1000\n", f"agents = {N}\n") + extra


def edited(text: str, *edits: Edit) -> str:
    _, doc = source_document(loads_design(text))
    return dumps(apply_edits(doc, edits))


def gamma(design) -> list[float]:
    """Γ_i^2 of every agent, as the scalar g of g·I (checked to be g·I)."""
    out = []
    for ag in design.agents:
        G = ag.network.learning_gain[2]
        np.testing.assert_array_equal(G, G[0, 0] * I3)
        out.append(float(G[0, 0]))
    return out


def test_paper_edit_resolves_per_agent_and_keeps_every_comment():
    C3 = [[300.0, -0.0, 0.0], [0.0, 300.0, 0.0], [0.0, 0.0, 300.0]]
    new = edited(PAPER, Edit("network", "learning_gain", {i: 257.0 for i in range(1, 5)}),
                 Edit("controller", "C", {3: [C3, 200.0]}))
    d = loads_design(new)
    assert gamma(d) == [257.0] * 4
    for ag in d.agents:  # Table 1: C^1 = 100 I, C^2 = 200 I; agent 3's C^1 edited to 300 I
        np.testing.assert_array_equal(ag.C[0], (300.0 if ag.index == 3 else 100.0) * I3)
        np.testing.assert_array_equal(ag.C[1], 200.0 * I3)
    lines = new.splitlines()
    for line in PAPER.splitlines():  # '#' is in no string of this file
        if line.startswith("#"):
            assert line in lines
        elif "#" in line:  # a trailing comment, maybe after a note
            assert line[line.index("#") + 1:].strip() in new
    (gline,) = [ln for ln in new.splitlines() if ln.startswith("learning_gain")]
    assert re.fullmatch(r"learning_gain = 257\.0 +# mascot synth: was 10\.0; paper: Gamma_i\^2 = diag\(10, 10, 10\)",
                        gline)
    assert gline.index("#") == 34  # the source's comment column
    assert "controller = { C = [[[300.0, 0.0, 0.0], [0.0, 300.0, 0.0], [0.0, 0.0, 300.0]], 200.0] }\n" in new
    assert "-0.0" not in new
    assert tomllib.loads(new)["network"]["learning_gain"] == 257.0  # a float, in the global section


def test_agents_default_uniform_then_two_agents_differ():
    text = ring(12)
    one = edited(text, Edit("network", "leakage", {i: 13.4 for i in range(1, 13)}))
    doc = tomllib.loads(one)
    assert doc["network"]["leakage"] == 13.4 and "agents" not in doc
    assert [ag.network.leakage[2] for ag in loads_design(one).agents] == [13.4] * 12
    want = [257.0] * 12
    want[2], want[6] = 100.0, 50.0
    two = edited(one, Edit("network", "learning_gain", dict(enumerate(want, start=1))))
    assert gamma(loads_design(two)) == want
    doc = tomllib.loads(two)
    assert doc["network"]["learning_gain"] == 257.0
    assert doc["agents"] == [{"index": 3, "network": {"learning_gain": 100.0}},
                             {"index": 7, "network": {"learning_gain": 50.0}}]
    # The first edit's note is kept; only the learning gain line and the new entries change.
    assert "leakage = 13.4  # mascot synth: was 2.0\n" in two
    assert "[[agents]]\nindex = 3\nnetwork = { learning_gain = 100.0 }\n" in two


def test_partial_edit_writes_only_the_agents_given():
    two = edited(ring(12), Edit("network", "leakage", {5: 3.0, 6: 2.0}))  # agent 6 already has 2.0
    doc = tomllib.loads(two)
    assert doc["network"]["leakage"] == 2.0 and doc["agents"] == [{"index": 5, "network": {"leakage": 3.0}}]
    assert [ag.network.leakage[2] for ag in loads_design(two).agents] == [2.0] * 4 + [3.0] + [2.0] * 7


INDEXED = """
[agents_default.network]  # apart from [agents_default]: tomlkit reads it through a proxy
learning_gain = 20.0    # the defaults' own Γ

[[agents]]
index = 2
network = { leakage = 7.0 }  # agent 2 leaks more
"""


def test_indexed_entry_and_agents_default_layer_get_their_values():
    text = ring(4, INDEXED)
    d = loads_design(text)
    assert [ag.network.leakage[2] for ag in d.agents] == [2.0, 7.0, 2.0, 2.0] and gamma(d) == [20.0] * 4
    new = edited(text, Edit("network", "leakage", {1: 13.4, 2: 20.0, 3: 13.4, 4: 13.4}),
                 Edit("network", "learning_gain", {i: 257.0 for i in range(1, 5)}))
    d = loads_design(new)
    assert [ag.network.leakage[2] for ag in d.agents] == [13.4, 20.0, 13.4, 13.4] and gamma(d) == [257.0] * 4
    doc = tomllib.loads(new)
    assert doc["network"]["leakage"] == 13.4 and doc["agents"] == [{"index": 2, "network": {"leakage": 20.0}}]
    # Γ is set by [agents_default.network], so it changes there; the global 10.0 stays.
    assert doc["network"]["learning_gain"] == 10.0 and doc["agents_default"]["network"]["learning_gain"] == 257.0
    assert "network = { leakage = 20.0 }  # mascot synth: leakage was 7.0; agent 2 leaks more\n" in new
    assert "learning_gain = 257.0   # mascot synth: was 20.0; the defaults' own Γ\n" in new  # same column


def test_diff_shows_only_the_changed_lines_and_dumps_keeps_the_text():
    _, doc = source_document(loads_design(PAPER))
    assert dumps(apply_edits(doc, [])) == PAPER
    assert dumps(doc, ["made by a test", ""]) == "# made by a test\n#\n\n" + PAPER
    new = dumps(apply_edits(doc, [Edit("network", "leakage", {i: 13.4 for i in range(1, 5)})]))
    lines = diff(PAPER, new, "a.toml", "b.toml").splitlines()
    assert lines[:2] == ["--- a.toml", "+++ b.toml"]
    assert [ln for ln in lines[2:] if ln[0] in "+-"] == [
        "-leakage = 2.0                     # paper: lambda_i^2 = 2",
        "+leakage = 13.4                    # mascot synth: was 2.0; paper: lambda_i^2 = 2"]
    assert diff(doc, new, "a", "b") == diff(PAPER, new, "a", "b")


def test_plain_dicts_still_work():
    # bench/bench_synth.py edits tomllib dicts and writes them with tomli_w.
    doc = tomllib.loads(ring(4))
    out = apply_edits(doc, [Edit("network", "leakage", {1: 13.4, 2: 13.4, 3: 5.0, 4: 13.4})])
    assert "agents" not in doc and out["agents"] == [{"index": 3, "network": {"leakage": 5.0}}]
    d = loads_design(tomli_w.dumps(out))
    assert [ag.network.leakage[2] for ag in d.agents] == [13.4, 13.4, 5.0, 13.4]


def run(capsys, *args):
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out


@pytest.mark.slow
def test_synth_gains_on_agents_default_design_writes_a_feasible_file(capsys, tmp_path):
    src, out = tmp_path / "ring12.toml", tmp_path / "ring12_synth.toml"
    src.write_text(ring(12), encoding="utf-8")
    code, text = run(capsys, "synth", "--gains", str(src), "-o", str(out), "--json")
    assert code == 0 and json.loads(text)["check"]["feasible"]
    code, text = run(capsys, "check", str(out), "--json", "--printed")
    rep = json.loads(text)
    # The paper's agents: docs/synth.md §6 reaches κ = 2 (bound by k_i = 2) with λ → 13.4, Γ → 257 I.
    assert code == 0 and rep["feasible"] and rep["kappa"] == pytest.approx(2.0, rel=1e-6)
    written = out.read_text(encoding="utf-8")
    assert "learning_gain = 257.0  # mascot synth: was 10.0\n" in written
    assert "leakage = 13.4  # mascot synth: was 2.0\n" in written
    changed = {"learning_gain = 10.0", "leakage = 2.0"}
    assert set(ring(12).splitlines()) - changed <= set(written.splitlines())
