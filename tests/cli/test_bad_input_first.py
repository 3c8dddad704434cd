"""Merely bad input is found before the work, and never crashes after it.

On main before these checks, an unwritable ``-o``/``--out`` was found only after the
simulations (exit 4), a leader that is NaN at t = 0 (``sqrt(-1-t)``, ``log(t)``,
``acos(2+t)``) went through every run to "NaN is not valid JSON" (exit 4), and a design
name read as mathtext (``$\\frac{1}$``) crashed the figures. Here the simulation entry
point is replaced by one that fails the test, so an exit 2 proves nothing was simulated.
"""

from __future__ import annotations

import json

import pytest

from mascot.cli import main
from _paths import ROOT

EXAMPLE = (ROOT / "examples" / "jin2023_uav.toml").read_text(encoding="utf-8")


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


@pytest.fixture
def no_work(monkeypatch):
    import mascot.simulate.backends as backends
    import mascot.verify.synth.constants as constants

    def fail(*args, **kwargs):
        raise AssertionError("work started before the output was checked")

    monkeypatch.setattr(backends, "_dispatch", fail)
    monkeypatch.setattr(constants, "synth_constants", fail)


@pytest.mark.parametrize("args, option", [
    (["report", "-o", "{f}/r.pdf"], "--output"),
    (["simulate", "--out", "{f}/out"], "--out"),
    (["codegen", "-o", "{f}/gen"], "-o"),
    (["synth", "-o", "{f}/fixed.toml"], "-o"),
    (["sweep", str(ROOT / "examples" / "sweeps" / "montecarlo.toml"), "-o", "{f}/r.parquet"], "-o"),
])
def test_an_unwritable_destination_is_refused_before_any_work(no_work, capsys, tmp_path, args, option):
    blocker = tmp_path / "a-file"  # a regular file where a folder is needed: unwritable even for root
    blocker.write_text("mine")
    code, _, err = _cli(capsys, *[a.format(f=blocker) for a in args])
    assert code == 2 and err.startswith(f"error: {option}: ") and err.count("\n") == 1, err
    assert blocker.read_text() == "mine"


@pytest.mark.parametrize("expression, value", [("sqrt(-1 - t)", "nan"), ("log(t)", "-inf"), ("acos(2 + t)", "nan")])
def test_a_leader_that_is_not_finite_at_t0_is_refused_when_loaded(capsys, tmp_path, expression, value):
    p = tmp_path / "d.toml"
    p.write_text(EXAMPLE.replace('output = ["sin(0.4*t + pi)"', f'output = ["{expression}"', 1), encoding="utf-8")
    code, _, err = _cli(capsys, "check", str(p))
    assert code == 2 and f"leader.output[1]: is {value} at t = 0" in err and err.count("\n") == 1, err


def test_an_uncertainty_that_is_not_finite_at_the_initial_state_is_refused(capsys, tmp_path):
    p = tmp_path / "d.toml"  # agent 1 starts at x2 = 0, where log(x2[0]) = -inf
    p.write_text(EXAMPLE.replace('uncertainty = { 2 = ["0.1*x2[0]"', 'uncertainty = { 2 = ["log(x2[0])"', 1),
                 encoding="utf-8")
    code, _, err = _cli(capsys, "check", str(p))
    assert code == 2 and "agents[1].uncertainty.2[1]: is -inf at t = 0 and the initial state of agent 1" in err, err


@pytest.mark.slow
def test_a_name_matplotlib_would_read_as_mathtext_is_drawn_as_text(capsys, tmp_path):
    p = tmp_path / "d.toml"
    p.write_text(EXAMPLE.replace('name = "jin2023-uav-attitude"', 'name = "$\\\\frac{1}$ and $x"', 1),
                 encoding="utf-8")
    code, out, err = _cli(capsys, "simulate", str(p), "--t-final", "0.02", "--variant", "tracking", "--json",
                          "--no-lyapunov", "--out", str(tmp_path / "o"))
    assert code == 0, err
    assert json.loads(out)["design"] == "$\\frac{1}$ and $x"
    assert (tmp_path / "o" / "outputs.png").stat().st_size > 10_000
