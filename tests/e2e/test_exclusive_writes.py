"""Tests of the exclusive final write (mascot.kernel.files, ``replace=False``) and of every writer of a user-named file.

Two runs started together both pass the up-front "exists?" check; the second used to
replace the first's output silently at its final rename. Here the race is made
deterministic: the destination file is created right after a writer's up-front check
(by wrapping that check), standing for the other run's output. Without ``--force`` the
write must then refuse, naming the option, and leave that file as it was; with
``--force`` it replaces it. Writers covered: the helpers themselves (with and without
hard links), ``report -o``, ``synth -o`` (the design writer), ``codegen -o``, ``sweep
-o`` and ``simulate --out``.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from mascot.kernel.errors import UsageError
from _paths import DESIGNS

FEASIBLE = DESIGNS / "feasible_scalar.toml"
THEIRS = b"the other run's output: must not change\n"


def _no_temporaries(folder: Path) -> bool:
    return not [f for f in os.listdir(folder) if f.endswith(".tmp")]


def _appears_after(monkeypatch, module, name: str, path_of):
    """Wrap ``module.name`` (an up-front check) so that the file ``path_of(*args)`` appears right after it."""
    real = getattr(module, name)

    def check(*args, **kwargs):
        out = real(*args, **kwargs)
        Path(path_of(*args, **kwargs)).write_bytes(THEIRS)
        return out

    monkeypatch.setattr(module, name, check)


@pytest.mark.parametrize("links", [True, False], ids=["hard links", "no hard links"])
def test_write_file_without_replace_never_replaces_a_file(tmp_path, monkeypatch, links):
    from mascot.kernel.files import write_file

    if not links:  # a file system without hard links: the name is claimed with O_EXCL instead
        def no_link(*args, **kwargs):
            raise OSError(errno.EPERM, "Operation not permitted")

        monkeypatch.setattr(os, "link", no_link)
    dest = tmp_path / "out.bin"
    assert write_file(dest, b"mine", option="-o", replace=False).read_bytes() == b"mine"
    with pytest.raises(UsageError) as info:
        write_file(dest, b"second", option="-o", replace=False)
    assert info.value.option == "-o" and "--force" in str(info.value) and "\n" not in str(info.value)
    assert dest.read_bytes() == b"mine" and _no_temporaries(tmp_path)
    write_file(dest, b"forced", option="-o", replace=True)
    assert dest.read_bytes() == b"forced" and _no_temporaries(tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["out.bin"]


def test_report_does_not_replace_a_pdf_that_appeared_while_it_worked(tmp_path, monkeypatch):
    import mascot.reports.pdf as build
    from mascot.design.loader import load_design

    design = load_design(FEASIBLE)
    out = tmp_path / "r.pdf"
    real = build.report_context

    def context(*args, **kwargs):  # the other report finishes while this one typesets
        out.write_bytes(THEIRS)
        return real(*args, **kwargs)

    monkeypatch.setattr(build, "report_context", context)
    with pytest.raises(UsageError) as info:
        build.build_report(design, design.text, out)
    assert info.value.option == "--output" and "--force" in str(info.value)
    assert out.read_bytes() == THEIRS and _no_temporaries(tmp_path)
    out.unlink()
    build.build_report(design, design.text, out, force=True)  # --force: replaced
    assert out.read_bytes().startswith(b"%PDF")


def test_the_design_writer_does_not_replace_a_file_that_appeared(tmp_path, monkeypatch):
    import mascot.design.writer as writer

    _appears_after(monkeypatch, writer, "check_replaceable", lambda path, **kw: path)
    out = tmp_path / "fixed.toml"
    with pytest.raises(UsageError) as info:
        writer.write_text(out, "name = 'x'\n")
    assert info.value.option == "-o" and out.read_bytes() == THEIRS and _no_temporaries(tmp_path)
    assert writer.write_text(out, "name = 'x'\n", force=True).read_text() == "name = 'x'\n"


def test_codegen_does_not_replace_a_file_that_appeared_in_its_new_folder(tmp_path, monkeypatch):
    import mascot.simulate.compiled.project as generate
    from mascot.design.loader import load_design

    out = tmp_path / "gen"
    _appears_after(monkeypatch, generate, "check_out_dir", lambda d, *a, **k: (out.mkdir(), out / "Makefile")[1])
    with pytest.raises(UsageError) as info:
        generate.generate_project(load_design(FEASIBLE), out)
    assert info.value.option == "-o" and (out / "Makefile").read_bytes() == THEIRS and _no_temporaries(out)


def test_sweep_does_not_replace_a_results_file_that_appeared(tmp_path, monkeypatch):
    import mascot.sweep.run as run

    (tmp_path / "s.toml").write_text('[[vary]]\nkey = "network.leakage"\nvalues = [2.0]\n[run]\nwhat = "check"\n')
    out = tmp_path / "r.csv"
    real = run.results_table

    def table(*args, **kwargs):  # another sweep wrote r.csv while this one ran
        out.write_bytes(THEIRS)
        return real(*args, **kwargs)

    monkeypatch.setattr(run, "results_table", table)
    with pytest.raises(UsageError) as info:
        run.run_sweep(tmp_path / "s.toml", out, serial=True)
    assert info.value.option == "-o" and out.read_bytes() == THEIRS and _no_temporaries(tmp_path)
    again = run.run_sweep(tmp_path / "s.toml", out, serial=True)  # r.csv is there now, with the journal: a rerun
    assert again["skipped"] == 1 and out.read_text().startswith("network.leakage,case,")


def test_simulate_does_not_replace_the_trajectory_of_a_run_that_wrote_first(tmp_path, monkeypatch):
    import mascot.kernel.files as files
    from mascot.simulate_cmd import run_simulate

    out = tmp_path / "sim"
    _appears_after(monkeypatch, files, "check_output_folder",
                   lambda path, **kw: (Path(path).mkdir(), Path(path) / "trajectory.npz")[1])
    args = dict(variant=None, observer=False, network=True, t_final=0.02, step=None, method="rk4", out=out,
                quiet=True, lyapunov=False, backend="python")
    with pytest.raises(UsageError) as info:
        run_simulate(FEASIBLE, force=False, **args)
    assert info.value.option == "--out" and (out / "trajectory.npz").read_bytes() == THEIRS
    assert sorted(os.listdir(out)) == ["trajectory.npz"]  # no metrics.json, no figure of the losing run
    monkeypatch.undo()
    summary, code = run_simulate(FEASIBLE, force=True, **args)
    assert code == 0 and (out / "trajectory.npz").read_bytes()[:2] == b"PK" and (out / "metrics.json").is_file()
