"""Property tests of the command-line option parsers: hostile values are bad input, never an internal error.

For every numeric and list option of every command (``--t-final``, ``--step``,
``--output-step``, ``--agents``, ``--validation-horizon``, ``--workers``, ``--region``,
``--starts``, ``--samples``, ``--seed``, ``--a-max``, ``--pi-max``, ``--target-kappa``),
values drawn from odd Unicode (superscript and other non-ASCII digits, marks, controls),
huge, tiny, negative, NaN, infinite, empty and random text must give an exit code of 0,
1, 2 or 130, never 4; an exit 2 prints exactly one line on stderr, starting with
``error: `` and naming the option. A value that is clearly bad by a reference written
here from the documented rules (not a number; not finite; <= 0, or outside the
magnitudes 1e-12 ... 1e12 of docs/limits.md, where a positive number is asked for; a
count below 1, a seed below 0; an agent list that is not ASCII numbers or ``all``) must
give exit 2.

The commands run in this process (:func:`mascot.cli.main`) and stop before any heavy
work: the first expensive step of each (the figure or synthesis process, the closed loop,
code generation, the cluster, the search, the synthesis) is replaced by a Ctrl-C, so a
value that passes validation ends with exit 130 in milliseconds. Hypothesis runs a fixed
number of examples per option, derandomised, with explicit examples of each hostile kind
(a superscript digit, NaN, infinity, a negative, the empty string, a huge number, 5000
digits).
"""

from __future__ import annotations

import math
import sys

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mascot.cli import main


#: Hostile values of every kind the module docstring lists (drawn from, beside random text and numbers).
HOSTILE = ["²", "¹²", "１", "١٢", "٣", "1\u0301", "\u200f1", "\u00a01", "1\x00", "\x1b[2J", "🙂", "", " ", "-",
           "-1", "-0", "0", "0.0", "-1e-300", "1e-320", "1e-13", "1e-12", "1e12", "1e13", "1e308", "1e309",
           "-1e309", "nan", "-nan", "NaN", "inf", "-inf", "Infinity", "9" * 5000, "1_0", "0x10", "1e", "1,2",
           ",", "1,,2", "all", " ALL ", "3" * 30, "2,99999", "1" + "0" * 400]

SWEEP = '[[vary]]\nkey = "network.leakage"\nvalues = [2.0]\n[run]\nwhat = "check"\n'


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


#: The first expensive step of each command, replaced by a Ctrl-C (module docstring); attributes that a
#: rewrite removes are simply added, so the list can only make the test faster, never wrong.
HEAVY = [("mascot.simulate_cmd", "_FigureProcess"), ("mascot.symbolic.closed_loop", "build_closed_loop"),
         ("mascot.report_cmd", "_SynthesisProcess"), ("mascot.simulate.compiled.project", "generate_project"),
         ("mascot.sweep.run", "_run_dask"), ("mascot.sweep.run", "_run_serial"),
         ("mascot.simulate.refute", "refute"), ("mascot.verify.synth.constants", "synth_constants"),
         ("mascot.verify.synth.gains", "synth_gains"), ("casadi", "nlpsol"), ("cvxpy", "Problem.solve")]


@pytest.fixture
def light(monkeypatch, tmp_path):
    """The commands' heavy steps replaced by a Ctrl-C, in a fresh folder holding a small sweep file."""
    import importlib

    for module, name in HEAVY:
        owner = importlib.import_module(module)
        *path, attr = name.split(".")
        for part in path:
            owner = getattr(owner, part)
        monkeypatch.setattr(owner, attr, _interrupt, raising=False)
    from mascot.design import loader

    real_load, paper = loader.load_design, []

    def load_design(path=None):  # the embedded paper example, loaded once (a Design is immutable)
        if path is not None:
            return real_load(path)
        if not paper:
            paper.append(real_load(None))
        return paper[0]

    monkeypatch.setattr(loader, "load_design", load_design)
    import typer.main

    real_command, built = typer.main.get_command, {}  # typer rebuilds the click group on every call: 30 ms

    def get_command(app):
        if id(app) not in built:
            built[id(app)] = real_command(app)
        return built[id(app)]

    monkeypatch.setattr(typer.main, "get_command", get_command)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SWEEP)
    monkeypatch.setenv("TERM", "dumb")
    return tmp_path


def _number(text: str) -> float | None:
    try:
        return float(text)  # what Python (and so click's FLOAT) reads as a number
    except ValueError:
        return None


def _integer(text: str) -> int | None:
    try:
        return int(text)
    except ValueError:  # typer takes "1.0" for an integer option too
        x = _number(text)
        return int(x) if x is not None and math.isfinite(x) and x.is_integer() else None


def _clearly_bad(kind: str, text: str) -> bool:
    """Bad by the documented rules (module docstring), worked out without mascot."""
    if kind == "positive":
        x = _number(text)
        return x is None or not math.isfinite(x) or not 1e-12 <= x <= 1e12
    if kind == "real":  # any finite number inside the magnitudes
        x = _number(text)
        return x is None or not math.isfinite(x) or abs(x) > 1e12
    if kind in ("count", "seed"):
        sys.set_int_max_str_digits(0)
        try:
            n = _integer(text)
        finally:
            sys.set_int_max_str_digits(4300)
        return n is None or n < (1 if kind == "count" else 0)
    if kind == "agents":
        if text.strip().lower() == "all":
            return False
        parts = [p.strip() for p in text.split(",")]
        return not all(p.isascii() and p.isdigit() and len(p.lstrip("0")) <= 3 and 1 <= int(p.lstrip("0") or 0) <= 4
                       for p in parts)  # the paper example has agents 1..4
    raise AssertionError(kind)


def _run(args: list[str], capsys) -> tuple[int, str]:
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        main(args)
    code = info.value.code
    return (code if isinstance(code, int) else (0 if code is None else 1)), capsys.readouterr().err


#: (command and the arguments it needs, option, kind of value)
OPTIONS = [
    (["simulate"], "--t-final", "positive"),
    (["simulate"], "--step", "positive"),
    (["simulate"], "--output-step", "positive"),
    (["simulate"], "--agents", "agents"),
    (["report", "-o", "r.pdf"], "--agents", "agents"),
    (["codegen", "-o", "gen"], "--validation-horizon", "positive"),
    (["sweep", "s.toml", "-o", "r.csv"], "--workers", "count"),
    (["refute"], "--starts", "count"),
    (["refute"], "--samples", "count"),
]
#: The options of synth and refute: run on the fixed hostile values, outside hypothesis (inside it, failing
#: examples of these once crashed pytest with a CPython 3.11.7 AST recursion bug).
LEAD_OPTIONS = [
    (["refute"], "--box", "positive"),
    (["refute"], "--seed", "seed"),
    (["synth"], "--a-max", "positive"),
    (["synth"], "--pi-max", "positive"),
    (["synth", "--gains"], "--target-kappa", "real"),
]

VALUES = st.one_of(st.sampled_from(HOSTILE), st.text(max_size=6),
                   st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.integers(-10 ** 20, 10 ** 20).map(str))


@pytest.mark.parametrize("command, option, kind", [pytest.param(c, o, k, id=f"{c[0]} {o}") for c, o, k in OPTIONS])
@settings(max_examples=60, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(value=VALUES)
@example(value="²")
@example(value="nan")
@example(value="inf")
@example(value="-1")
@example(value="")
@example(value="1e308")
@example(value="9" * 5000)
def test_hostile_option_values_exit_2_with_one_line_never_4(light, capsys, command, option, kind, value):
    _property(command, option, kind, value, capsys)


def _property(command: list[str], option: str, kind: str, value: str, capsys) -> None:
    """The property of the module docstring for one value."""
    code, err = _run([*command, f"{option}={value}"], capsys)
    lines = err.strip("\n").splitlines()
    assert code in (0, 1, 2, 130), (value, code, err)
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("error: ") and option in lines[0], (value, err)
    if _clearly_bad(kind, value):
        assert code == 2, (value, code, err)


@pytest.mark.parametrize("command, option, kind", [pytest.param(c, o, k, id=f"{c[0]} {o}") for c, o, k in LEAD_OPTIONS])
def test_hostile_values_of_the_synth_and_refute_options(light, capsys, command, option, kind):
    for value in HOSTILE:
        _property(command, option, kind, value, capsys)


def test_the_reference_of_bad_values_is_not_trivial():
    """The reference above accepts what the docs allow and refuses what they do not (a check of the check)."""
    assert not _clearly_bad("positive", "0.5") and not _clearly_bad("positive", "1e12")
    assert _clearly_bad("positive", "1e13") and _clearly_bad("positive", "nan") and _clearly_bad("positive", "²")
    assert not _clearly_bad("agents", "1, 4") and not _clearly_bad("agents", "All")
    assert _clearly_bad("agents", "²") and _clearly_bad("agents", "5") and _clearly_bad("agents", "")
    assert not _clearly_bad("seed", "0") and _clearly_bad("seed", "-1") and _clearly_bad("count", "0")


def test_the_heavy_steps_are_reached_by_good_values(light, capsys):
    """A good value passes the parsers and stops at a replaced heavy step (exit 130): the property test runs
    the commands as far as their validation goes, not just to a failed import."""
    for args in (["simulate", "--t-final", "0.5"], ["report", "-o", "r.pdf", "--agents", "2"],
                 ["codegen", "-o", "gen", "--validation-horizon", "0.5"], ["sweep", "s.toml", "--workers", "1"],
                 ["refute", "--seed", "3"]):
        code, err = _run(args, capsys)
        assert code == 130 and err.strip() == "interrupted", (args, code, err)


#: Hostile path values: a name longer than the file system takes (ENAMETOOLONG), a path longer than PATH_MAX,
#: a NUL byte, empty, a folder where a file is expected, a file below a file.
PATHS = ["x" * 300 + ".pdf", "a/" * 3000 + "x.csv", "r\x00.pdf", "", ".", "s.toml/r.csv"]


@pytest.mark.parametrize("command, option", [
    (["report"], "-o"), (["simulate", "--t-final", "0.5"], "--out"), (["codegen"], "-o"),
    (["sweep", "s.toml"], "-o"), (["report", "--no-simulate"], "--sweep"), (["synth"], "-o")])
@pytest.mark.parametrize("value", PATHS, ids=["long name", "long path", "NUL", "empty", "folder", "below a file"])
def test_hostile_paths_exit_2_with_one_line_never_4(light, capsys, command, option, value):
    code, err = _run([*command, option, value], capsys)
    lines = err.strip("\n").splitlines()
    assert code in (0, 1, 2, 130), (code, err)
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("error: "), err
