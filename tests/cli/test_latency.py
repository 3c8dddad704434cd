"""The latency and CLI half of issue 16: ``--backend auto``, progress lines, outputs, help.

What is tested here is behaviour, never a speed (speed is bench/bench_latency.py's):
which backend ``auto`` picks and that the output says so, the float32 / float64
trajectory files, the single SX evaluator of the Lyapunov audit against the MX
Functions it replaces, the progress lines (shown on a terminal, named, absent under
``--json`` / ``--quiet``), the default output folder, and the help text (no
``<bool>``, every choice listed and equal to the library's own list).
"""

from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _cache import build_cache
from mascot.cli import main
from _paths import DESIGNS, ROOT

COMMANDS = ("check", "simulate", "report", "refute", "synth", "codegen", "sweep")


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


def _mascot(*args: str, cwd: Path | None = None, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, cwd=cwd,
                          env={**os.environ, "COLUMNS": "240", **env}, timeout=600)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    with build_cache(tmp_path_factory.getbasetemp() / "mascot-cache-latency") as root:
        yield root


# --- which backend "auto" is -------------------------------------------------------------------------------------

class _Design:
    faults = ()


def test_auto_resolves_to_c_only_with_a_compiler_a_c_method_no_faults_and_a_long_enough_run() -> None:
    from mascot.kernel.errors import UsageError
    from mascot.simulate.backends import AUTO_MIN_WORK, resolve_backend

    d = _Design()
    assert resolve_backend(d, "auto", "rk4", compiler=True) == ("c", "auto: a C compiler was found")
    assert resolve_backend(d, "auto", "rk45", compiler=True, work=AUTO_MIN_WORK)[0] == "c"
    assert resolve_backend(d, "auto", "rk4", compiler=False)[0] == "python"
    assert resolve_backend(d, "auto", "cvodes", compiler=True)[0] == "python"
    assert resolve_backend(d, "auto", "rk4", compiler=True, work=AUTO_MIN_WORK / 2)[0] == "python"
    faulty = _Design()
    faulty.faults = ("a fault",)
    assert resolve_backend(faulty, "auto", "rk4", compiler=True)[0] == "python"
    assert resolve_backend(d, "c", "rk4", compiler=True) == ("c", "")  # an explicit choice is kept as it is
    assert resolve_backend(d, "auto", "rk45", compiler=True, work=AUTO_MIN_WORK / 2)[0] == "c"  # c's method
    with pytest.raises(UsageError, match="no C compiler") as exc:  # c without a compiler: refused before any work
        resolve_backend(d, "c", "rk4", compiler=False)
    assert exc.value.option == "--backend"
    with pytest.raises(UsageError) as exc:
        resolve_backend(d, "fortran", "rk4", compiler=True)
    assert exc.value.option == "--backend"


def test_resolve_backend_looks_for_the_compiler(monkeypatch) -> None:
    import mascot.codegen.toolchain as toolchain
    from mascot.design.loader import load_design
    from mascot.simulate.backends import resolve_backend, run_work

    design = load_design(None)  # the paper example: 20 s at 1e-4 s, 144 states: 2.9e7 state-steps
    monkeypatch.setattr(toolchain, "have_compiler", lambda: False)
    assert resolve_backend(design, "auto", "rk4", work=run_work(design, 20.0, 1e-4))[0] == "python"
    monkeypatch.setattr(toolchain, "have_compiler", lambda: True)
    assert resolve_backend(design, "auto", "rk4", work=run_work(design, 20.0, 1e-4))[0] == "c"
    # 500 steps: no build for that; the same 500 steps in 100 runs of one build (a sweep): worth one
    assert resolve_backend(design, "auto", "rk4", work=run_work(design, 0.05, 1e-4))[0] == "python"
    assert resolve_backend(design, "auto", "rk4", work=run_work(design, 0.05, 1e-4, runs=100))[0] == "c"


@pytest.mark.slow
def test_simulate_says_which_backend_ran_and_stores_float32_unless_asked(capsys, tmp_path) -> None:
    from mascot.simulate.trajectory import load_npz

    code, out, err = _cli(capsys, "simulate", "--t-final", "0.02", "--no-observer", "--no-lyapunov", "--json",
                          "--out", str(tmp_path / "a"))
    assert code == 0 and err == "", err
    doc = json.loads(out)
    assert doc["backend"] == "python" and doc["backend_requested"] == "auto"
    assert doc["backend_reason"].startswith("auto: ")  # a short run, or no compiler: either way it says why
    assert doc["trajectory_precision"] == "float32"
    with np.load(tmp_path / "a" / "trajectory.npz") as z:
        assert z["w"].dtype == np.dtype("<f4") and z["u"].dtype == np.dtype("<f4") and z["t"].dtype == np.dtype("<f8")
    code, out, _ = _cli(capsys, "simulate", "--t-final", "0.02", "--no-observer", "--no-lyapunov", "--json",
                        "--full-trajectory", "--backend", "python", "--out", str(tmp_path / "b"))
    assert code == 0 and json.loads(out)["trajectory_precision"] == "float64"
    with np.load(tmp_path / "b" / "trajectory.npz") as z:
        assert z["w"].dtype == np.dtype("<f8")
    short, meta = load_npz(tmp_path / "a" / "trajectory.npz")
    full, _ = load_npz(tmp_path / "b" / "trajectory.npz")
    assert meta["precision"] == "float32" and short.w.dtype == np.float64  # read back as float64
    np.testing.assert_allclose(short.w, full.w, rtol=2 ** -23, atol=1e-30)  # float32 rounding, nothing else
    # metrics come from the run itself, not from the stored float32 samples: both runs give the same numbers
    a = json.loads((tmp_path / "a" / "metrics.json").read_text())["metrics"]
    b = json.loads((tmp_path / "b" / "metrics.json").read_text())["metrics"]
    assert a == b


@pytest.mark.slow
@pytest.mark.build
def test_the_c_backend_is_named_in_the_output(cache, capsys, tmp_path) -> None:
    code, out, _ = _cli(capsys, "simulate", "--t-final", "0.05", "--no-observer", "--no-lyapunov", "--backend", "c",
                        "--out", str(tmp_path / "c"))
    assert code == 0 and "rk4 on the c backend" in " ".join(out.split())
    doc = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert doc["backend"] == "c" and doc["backend_reason"] is None


@pytest.mark.slow
@pytest.mark.build
def test_report_interrupted_in_a_compiled_simulation_exits_130_and_writes_nothing(cache, capsys, tmp_path,
                                                                                monkeypatch) -> None:
    """The C path of test_interrupts.py's report test: a SIGINT while the compiled simulator runs."""
    import mascot.simulate.compiled.backend as csim

    def sigint(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)
        raise AssertionError("SIGINT did not interrupt")  # pragma: no cover

    monkeypatch.setattr(csim, "run_simulator", sigint)
    code, _, err = _cli(capsys, "report", str(DESIGNS / "region_scalar.toml"), "--backend", "c", "-o",
                        str(tmp_path / "r.pdf"))
    assert code == 130 and err.strip() == "interrupted"
    assert list(tmp_path.iterdir()) == []


# --- the audit's one SX Function ----------------------------------------------------------------------------------

def test_the_audit_evaluator_equals_the_mx_functions_of_v_and_vdot() -> None:
    from mascot.design.loader import load_design
    from mascot.simulate.lyapunov_audit import _evaluator
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.lyapunov import lyapunov_terms

    design = load_design(None)
    loop = build_closed_loop(design, "tracking", observer=True, network=True)
    lyap = lyapunov_terms(design, loop)
    rng = np.random.default_rng(16)
    K = 7
    t = rng.uniform(0, 20, K)
    w = np.asarray(loop.w0, dtype=float)[:, None] + rng.normal(0, 0.3, (lyap.size, K))
    got = [np.asarray(v).ravel() for v in _evaluator(lyap).map(K)(t[None, :], w)]
    want = [np.asarray(v).ravel() for v in lyap.terms.map(K)(t[None, :], w)]
    want.append(np.asarray(lyap.Vdot.map(K)(t[None, :], w)).ravel())
    assert len(got) == len(want)
    for g, v in zip(got, want):
        np.testing.assert_allclose(g, v, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(v).max())))


def test_an_audit_prepared_before_its_samples_is_the_audit_built_with_them() -> None:
    """``prepare_audit`` (what the report builds while the audited run ends) then ``run_audit(prepared=...)``: the
    audit of ``run_audit`` alone, value for value; the check it is given is the one it uses."""
    from mascot.design.loader import load_design
    from mascot.simulate.lyapunov_audit import prepare_audit, run_audit
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.verify.check import check_design

    design = load_design(None)
    loop = build_closed_loop(design, "tracking", observer=True, network=True)
    rng = np.random.default_rng(12)
    K = 9
    t = np.linspace(0.0, 2.0, K)
    w = np.asarray(loop.w0, dtype=float)[None, :] + rng.normal(0, 0.05, (K, loop.size))
    alone = run_audit(design, loop, t, w)
    report = check_design(design.as_run("tracking"))
    prepared = prepare_audit(design, loop, report)
    assert prepared.report is report and prepared.lyap.size == loop.size
    ahead = run_audit(design, loop, t, w, prepared=prepared)
    for a, b in [(alone.V, ahead.V), (alone.Vdot, ahead.Vdot), *((alone.components[k], ahead.components[k])
                                                                  for k in alone.components)]:
        assert np.array_equal(a, b, equal_nan=True)
    assert alone.notes == ahead.notes and alone.verdict == ahead.verdict
    assert [c.M_required for c in alone.checks] == [c.M_required for c in ahead.checks]


# --- progress lines -----------------------------------------------------------------------------------------------

def test_screen_keeps_long_phases_drops_short_ones_and_is_silent_when_quiet_or_not_a_terminal(monkeypatch) -> None:
    from rich.console import Console

    import mascot.screen as cmd

    buf = io.StringIO()
    screen = cmd.Screen(console=Console(file=buf, force_terminal=True, width=120, color_system=None))
    monkeypatch.setattr(cmd, "SHOW_AFTER", 1e9)
    with screen.phase("a short phase"):
        pass
    monkeypatch.setattr(cmd, "SHOW_AFTER", 0.0)
    task = screen.start("simulating something", total=2.0)
    screen.advance(task, 1.0)
    screen.done(task)
    screen.close()
    final = buf.getvalue().rsplit("\x1b[2K", 1)[-1]  # the last frame drawn
    assert "simulating something" in buf.getvalue() and "a short phase" in buf.getvalue()
    assert "simulating something" in final
    for quiet, console in ((True, Console(file=io.StringIO(), force_terminal=True)),
                           (False, Console(file=io.StringIO(), force_terminal=False))):
        s = cmd.Screen(quiet, console=console)
        with s.phase("anything"):
            pass
        s.close()
        assert console.file.getvalue() == ""


@pytest.mark.subprocess
@pytest.mark.slow
def test_simulate_names_its_phases_on_a_terminal_also_with_json_and_quiet_keeps_stderr_clean(tmp_path) -> None:
    args = ("simulate", "--t-final", "0.05", "--backend", "python")
    p = _mascot(*args, "--out", str(tmp_path / "a"), TTY_COMPATIBLE="1")
    assert p.returncode in (0, 1), p.stderr
    for name in ("building the closed loop (with observer)", "simulating (with observer, python, rk4)",
                 "simulating (without observer, python, rk4)", "writing the trajectories", "Lyapunov audit of (77)",
                 "drawing the figures (second process)", "drawing the Lyapunov figure"):
        assert name in p.stderr, name
    assert (tmp_path / "a" / "lyapunov.png").exists() and (tmp_path / "a" / "compare_tracking.png").exists()
    p = _mascot(*args, "--json", "--out", str(tmp_path / "b"), TTY_COMPATIBLE="1")
    assert p.returncode in (0, 1) and "simulating (with observer, python, rk4)" in p.stderr, p.stderr
    assert json.loads(p.stdout)["t_final"] == 0.05  # stdout stays one JSON object
    p = _mascot(*args, "--quiet", "--out", str(tmp_path / "c"), TTY_COMPATIBLE="1")
    assert p.returncode in (0, 1) and p.stderr == "", p.stderr


# --- outputs where a user expects them ----------------------------------------------------------------------------

@pytest.mark.slow
def test_simulate_without_out_writes_one_folder_per_design_here_and_says_where(capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(capsys, "simulate", "--t-final", "0.02", "--no-observer", "--no-lyapunov")
    assert code == 0, err
    folder = tmp_path / "jin2023-uav-attitude-simulation" / "as-printed"
    assert (folder / "trajectory.npz").exists() and (folder / "metrics.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["jin2023-uav-attitude-simulation"]
    assert f"wrote jin2023-uav-attitude-simulation/as-printed ({folder})" in out


@pytest.mark.subprocess
def test_gitignore_covers_what_the_readme_commands_write() -> None:
    paths = ["jin2023-uav-attitude-simulation/as-printed/trajectory.npz", "jin2023-uav-attitude-report.pdf",
             "report-with-sweep.pdf", "mc.parquet", "mc.parquet.cases.jsonl", "mc.png", "fixed.toml",
             "examples/sweeps/montecarlo.results.parquet", "examples/sweeps/montecarlo.results.png",
             "mascot-out/x/y/metrics.json"]
    if subprocess.run(["git", "-C", str(ROOT), "rev-parse"], capture_output=True).returncode != 0:
        pytest.skip("not a git checkout")
    p = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "--no-index", *paths], capture_output=True, text=True)
    assert sorted(p.stdout.split()) == sorted(paths)


# --- help ---------------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def helps() -> dict[str, str]:
    return {c: _mascot(*([c] if c else []), "--help").stdout for c in ("", *COMMANDS)}


@pytest.mark.slow
def test_no_bool_placeholder_in_any_help(helps) -> None:
    for command, text in helps.items():
        assert "Usage:" in text, command
        assert "<bool>" not in text, command


def test_choices_are_listed_and_equal_the_library_lists(helps) -> None:
    from typing import get_args

    from mascot import cli
    from mascot.design.resolved import VARIANTS
    from mascot.refute_cmd import RATES
    from mascot.simulate.backends import BACKEND_CHOICES, C_METHODS, PYTHON_METHODS

    assert get_args(cli.Variant) == VARIANTS and get_args(cli.Backend) == BACKEND_CHOICES
    assert set(get_args(cli.Method)) == set(PYTHON_METHODS) | set(C_METHODS)
    for command, option, choices in (("simulate", "--variant", VARIANTS), ("codegen", "--variant", VARIANTS),
                                     ("simulate", "--backend", BACKEND_CHOICES), ("report", "--backend", BACKEND_CHOICES),
                                     ("simulate", "--method", get_args(cli.Method)),
                                     ("report", "--method", get_args(cli.Method)), ("refute", "--rate", RATES),
                                     ("synth", "--solver", ("clarabel", "scs"))):
        row = next(line for line in helps[command].splitlines() if re.search(rf"\s{re.escape(option)}\s", line))
        assert "|".join(choices) in row, (command, option, row)


def test_an_invalid_choice_is_one_line_naming_the_option(capsys) -> None:
    code, out, err = _cli(capsys, "simulate", "--backend", "fortran")
    assert code == 2 and out == "" and err.count("\n") == 1 and "--backend" in err


def test_readme_command_table_lists_every_option_of_every_command(helps) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for command in COMMANDS:
        row = next(line for line in readme.splitlines() if line.startswith(f"| `mascot {command} "))
        options = set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", helps[command])) - {"--help"}
        short = {o: m.group(1) for o in options  # "-o" stands for its long form in the table
                 if (m := re.search(rf"{re.escape(o)}\s+(-[a-z])\s", helps[command]))}
        missing = sorted(o for o in options if o not in row and not (o in short and f"{short[o]} " in row))
        assert not missing, (command, missing)
