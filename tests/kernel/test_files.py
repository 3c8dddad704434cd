"""Tests of mascot.kernel.files and its users: no write through a link, no read of a FIFO, no silent replace.

Hostile inputs: a symbolic link planted at a predictable temporary name or inside an
output folder, a FIFO given as a design, sweep or base file, an unrelated file given as
a sweep's output, a journal whose last line a crash cut. Every command-line run is a
subprocess with a timeout, so a regression that blocks fails instead of hanging.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import stat
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from mascot.kernel.errors import DesignError, UsageError
from _paths import DESIGNS

FEASIBLE = DESIGNS / "feasible_scalar.toml"
VICTIM = b"precious: must not change\n"
needs_links = pytest.mark.skipif(not hasattr(os, "symlink") or os.name == "nt", reason="needs POSIX symlinks")
needs_fifo = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs os.mkfifo")

SWEEP = """
name = "safe-files"
base = "base.toml"
[[vary]]
key = "network.leakage"
values = [2.0, 4.0]
[run]
what = "check"
"""


def _cli(*args: str, cwd: Path, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def _victim(tmp_path: Path) -> Path:
    v = tmp_path / "victim.txt"
    v.write_bytes(VICTIM)
    return v


def _sweep(tmp_path: Path) -> Path:
    shutil.copyfile(FEASIBLE, tmp_path / "base.toml")
    p = tmp_path / "s.toml"
    p.write_text(SWEEP)
    return p


def _one_line_error(p: subprocess.CompletedProcess, *fragments: str) -> None:
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    for f in fragments:
        assert f in p.stderr, p.stderr


# -- the helpers -----------------------------------------------------------------------
@needs_links
def test_atomic_file_refuses_a_link_and_a_failed_write_leaves_nothing(tmp_path):
    from mascot.kernel.files import atomic_file, write_file

    victim = _victim(tmp_path)
    dest = tmp_path / "out.bin"
    os.symlink(victim, dest)
    with pytest.raises(UsageError, match="symbolic link") as info:
        write_file(dest, b"x", option="--out")
    assert info.value.option == "--out" and victim.read_bytes() == VICTIM and dest.is_symlink()
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")  # a dangling link would create its target
    with pytest.raises(UsageError, match="symbolic link"):
        write_file(tmp_path / "dangling", b"x", option="-o")
    assert not (tmp_path / "nowhere").exists()
    keep = tmp_path / "keep.txt"
    keep.write_text("old")
    os.chmod(keep, 0o640)
    with pytest.raises(RuntimeError), atomic_file(keep, option="-o", text=True) as f:
        f.write("new, half written")
        raise RuntimeError("stop")
    assert keep.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "keep.txt", "out.bin", "victim.txt"]
    write_file(keep, "new", option="-o")
    assert keep.read_text() == "new" and stat.S_IMODE(keep.stat().st_mode) == 0o640  # permissions kept


@needs_fifo
def test_read_regular_file_refuses_fifos_devices_and_directories(tmp_path):
    from mascot.kernel.files import read_regular_file

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    cases = [(fifo, "named pipe (FIFO)"), (tmp_path, "is a directory")]
    if Path("/dev/null").exists():
        cases.append((Path("/dev/null"), "character device"))
    for path, fragment in cases:
        with pytest.raises(DesignError) as info:
            read_regular_file(path, limit=100, expected="a design file (.toml)", key="base")
        assert fragment in info.value.message and info.value.key == "base" and str(path) in str(info.value)
    regular = tmp_path / "a.toml"
    regular.write_bytes(b"x" * 10)
    assert read_regular_file(regular, limit=10) == b"x" * 10
    with pytest.raises(DesignError, match="more than the limit of 9"):
        read_regular_file(regular, limit=9)


@needs_fifo
def test_a_fifo_swapped_in_after_the_stat_is_caught_on_the_open_file(tmp_path, monkeypatch):
    """The path passes the stat, then is a FIFO when opened: O_NONBLOCK and fstat refuse it without blocking."""
    from mascot.kernel import files
    from mascot.kernel.files import read_regular_file

    regular, fifo = tmp_path / "ok.toml", tmp_path / "pipe.toml"
    regular.write_text("x = 1\n")
    os.mkfifo(fifo)
    real_stat = os.stat
    monkeypatch.setattr(files.os, "stat", lambda p, *a, **k: real_stat(regular if Path(p) == fifo else p, *a, **k))
    outcome: list[BaseException | bytes] = []

    def read() -> None:
        try:
            outcome.append(read_regular_file(fifo, limit=100))
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            outcome.append(exc)

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(60)
    if t.is_alive():  # unblock the reader, then fail
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("read_regular_file blocked on a FIFO")
    assert isinstance(outcome[0], DesignError) and "named pipe" in outcome[0].message


# -- 1. writes never follow links ------------------------------------------------------
@pytest.mark.subprocess
@pytest.mark.slow
@needs_links
def test_report_ignores_a_link_planted_at_the_old_temporary_name(tmp_path):
    victim = _victim(tmp_path)
    os.symlink(victim, tmp_path / ".r.pdf.partial")
    p = _cli("report", str(FEASIBLE), "-o", "r.pdf", "--no-simulate", cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    assert victim.read_bytes() == VICTIM
    out = tmp_path / "r.pdf"
    assert not out.is_symlink() and out.read_bytes().startswith(b"%PDF")
    assert (tmp_path / ".r.pdf.partial").is_symlink()  # left alone, not used
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


@pytest.mark.subprocess
@needs_links
def test_report_refuses_an_output_that_is_a_link_even_with_force(tmp_path):
    victim = _victim(tmp_path)
    os.symlink(victim, tmp_path / "r.pdf")
    p = _cli("report", str(FEASIBLE), "-o", "r.pdf", "--no-simulate", "--force", cwd=tmp_path, timeout=300)
    _one_line_error(p, "--output", "symbolic link")
    assert victim.read_bytes() == VICTIM and (tmp_path / "r.pdf").is_symlink()


@needs_links
@pytest.mark.parametrize("name", ["Makefile", "mascot_model.c", "mascot_codegen.json", "libmascot.a"])
def test_codegen_refuses_a_link_inside_the_output_folder(tmp_path, name):
    from mascot.simulate.compiled.project import generate_project
    from mascot.design.loader import load_design

    victim = _victim(tmp_path)
    gen = tmp_path / "gen"
    gen.mkdir()
    os.symlink(victim, gen / name)
    with pytest.raises(UsageError) as info:
        generate_project(load_design(FEASIBLE), gen, force=True)
    assert info.value.option == "-o" and str(gen / name) in str(info.value) and "symbolic link" in str(info.value)
    assert victim.read_bytes() == VICTIM
    assert sorted(os.listdir(gen)) == [name]  # refused before anything was written
    (gen / name).unlink()
    project = generate_project(load_design(FEASIBLE), gen, force=True)
    assert sorted(os.listdir(gen)) == sorted(project.files)  # no temporary file left behind
    assert all(stat.S_ISREG(os.lstat(gen / f).st_mode) for f in project.files)
    assert victim.read_bytes() == VICTIM


@needs_links
def test_refuse_links_below_walks_the_whole_tree(tmp_path):
    from mascot.kernel.files import check_output_folder, refuse_links_below

    outside = tmp_path / "outside"
    outside.mkdir()
    out = tmp_path / "out"
    (out / "a" / "b" / "c").mkdir(parents=True)
    (out / "a" / "file.txt").write_text("x")
    refuse_links_below(out, "-o")  # regular files and folders only: fine
    os.symlink(outside, out / "a" / "b" / "c" / "deep")
    with pytest.raises(UsageError) as info:
        refuse_links_below(out, "-o")
    assert info.value.option == "-o" and str(out / "a" / "b" / "c" / "deep") in str(info.value)
    with pytest.raises(UsageError, match="is not empty"):
        check_output_folder(out, option="--out", force=False)
    with pytest.raises(UsageError, match="symbolic link inside the output folder"):
        check_output_folder(out, option="--out", force=True)
    (out / "a" / "b" / "c" / "deep").unlink()
    os.symlink(out, tmp_path / "via-link")
    assert check_output_folder(tmp_path / "via-link", option="--out", force=True) == tmp_path / "via-link"
    if hasattr(os, "mkfifo"):  # a FIFO would make a compiler writing there block
        os.mkfifo(out / "a" / "mascot_ctrl1.o")
        with pytest.raises(UsageError, match="named pipe"):
            refuse_links_below(out, "-o")


#: The three plantings of issue 25: a folder that make writes into, linked to a folder outside the output.
PLANTINGS = {"build/lib": [], "target/build": ["--target", "cortex-m4f"],
             "fmu/mascot_feasible_scalar_closed_loop/binaries": ["--fmu"]}


@needs_links
@pytest.mark.parametrize("planted", list(PLANTINGS))
def test_codegen_build_refuses_a_link_planted_deep_in_the_output_folder(tmp_path, planted, capsys):
    from mascot.cli import main

    if planted.startswith("fmu"):
        pytest.importorskip("fmpy")
    outside = tmp_path / "outside"
    outside.mkdir()
    out = tmp_path / "DIR"
    (out / planted).parent.mkdir(parents=True)
    os.symlink(outside, out / planted)
    with pytest.raises(SystemExit) as info:
        main(["codegen", str(FEASIBLE), "-o", str(out), "--force", "--build", *PLANTINGS[planted]])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count("\n") == 1, err
    assert err.startswith("error: -o: ") and f"{out / planted} is a symbolic link" in err
    assert os.listdir(outside) == [] and sorted(os.listdir(out)) == [planted.split("/")[0]]  # nothing written


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A generated project of the feasible design, with its target folder and FMU folders (no build)."""
    from mascot.simulate.compiled.project import generate_project
    from mascot.deploy.targets.boards import get_target
    from mascot.deploy.targets.image import write_target
    from mascot.design.loader import load_design

    root = tmp_path_factory.mktemp("planted")
    design = load_design(FEASIBLE)
    gen = generate_project(design, root / "DIR", force=True)
    write_target(gen, get_target("cortex-m4f"))
    fmu = None
    if importlib.util.find_spec("fmpy") is not None:
        from mascot.deploy.fmu.writer import write_fmus

        fmu = write_fmus(gen, design)
    return design, gen, fmu


@needs_links
@pytest.mark.parametrize("planted", list(PLANTINGS))
def test_a_link_planted_after_generation_is_refused_right_before_make(tmp_path, generated, planted):
    """Between the up-front check and make, a link can appear: each build checks the tree again, and make never runs."""
    design, gen, fmu = generated
    out = Path(gen.out_dir)
    outside = tmp_path / "outside"
    outside.mkdir()
    (out / planted).parent.mkdir(parents=True, exist_ok=True)
    os.symlink(outside, out / planted)
    try:
        with pytest.raises(UsageError) as info:
            if planted == "build/lib":
                from mascot.deploy.validation import validate_project

                validate_project(design, out, gen, 0.01, 4, None, True, True)
            elif planted == "target/build":
                from mascot.deploy.targets.qemu_run import run_target
                from mascot.deploy.targets.boards import get_target

                run_target(gen, get_target("cortex-m4f"))
            else:
                if fmu is None:
                    pytest.skip("needs FMPy")
                from mascot.deploy.fmu.writer import build_fmus

                build_fmus(out, fmu)
        assert info.value.option == "-o" and f"{out / planted} is a symbolic link" in str(info.value)
        assert os.listdir(outside) == []
        assert not (out / "mascot_sim").exists() and not (out / "target" / "image.elf").exists()
    finally:
        (out / planted).unlink()


@needs_links
def test_save_npz_ignores_a_link_at_the_old_tmp_name_and_refuses_a_linked_output(tmp_path):
    from mascot.simulate.trajectory import SimulationResult, load_npz, save_npz

    K, N, m = 3, 2, 1
    res = SimulationResult(t=np.arange(K) * 0.1, w=np.zeros((K, 4)), y=np.zeros((K, N, m)), yd=np.zeros((K, m)),
                           z1=np.zeros((K, N, m)), u=np.zeros((K, N, m)), diverged=False, diverged_at=None,
                           diverged_agent=None, steps=2, wall_time=0.0, method="rk4", step=0.1)
    victim = _victim(tmp_path)
    os.symlink(victim, tmp_path / "trajectory.npz.tmp")
    out = save_npz(res, tmp_path / "trajectory.npz", {"design": "x"})
    assert victim.read_bytes() == VICTIM and not out.is_symlink()
    assert load_npz(out)[1]["design"] == "x"
    os.symlink(victim, tmp_path / "linked.npz")
    with pytest.raises(UsageError, match="symbolic link"):
        save_npz(res, tmp_path / "linked.npz")
    assert victim.read_bytes() == VICTIM


@needs_links
def test_design_writer_refuses_a_link_even_with_force(tmp_path):
    from mascot.design.writer import write_text

    victim = _victim(tmp_path)
    os.symlink(victim, tmp_path / "out.toml")
    with pytest.raises(UsageError, match="symbolic link") as info:
        write_text(tmp_path / "out.toml", "name = 'x'\n", force=True)
    assert info.value.option == "-o" and victim.read_bytes() == VICTIM
    assert write_text(tmp_path / "new.toml", "a = 1\n").read_text() == "a = 1\n"


@needs_links
def test_sweep_refuses_linked_results_and_journal(tmp_path):
    from mascot.sweep.run import run_sweep

    p = _sweep(tmp_path)
    victim = _victim(tmp_path)
    os.symlink(victim, tmp_path / "r.csv")
    with pytest.raises(UsageError, match="symbolic link") as info:
        run_sweep(p, tmp_path / "r.csv", serial=True, force=True)
    assert info.value.option == "-o"
    os.symlink(victim, tmp_path / "j.csv.cases.jsonl")
    with pytest.raises(UsageError, match="symbolic link"):
        run_sweep(p, tmp_path / "j.csv", serial=True)
    assert victim.read_bytes() == VICTIM and not (tmp_path / "j.csv").exists()


# -- 2. special files never block ------------------------------------------------------
@pytest.mark.subprocess
@needs_fifo
def test_check_of_a_fifo_returns_at_once_with_exit_2(tmp_path):
    os.mkfifo(tmp_path / "design.toml")
    p = _cli("check", "design.toml", cwd=tmp_path, timeout=120)
    _one_line_error(p, "design.toml", "named pipe (FIFO)")


@pytest.mark.subprocess
@needs_fifo
def test_sweep_of_a_fifo_returns_at_once_with_exit_2(tmp_path):
    os.mkfifo(tmp_path / "s.toml")
    p = _cli("sweep", "s.toml", "--serial", cwd=tmp_path, timeout=120)
    _one_line_error(p, "s.toml", "named pipe (FIFO)")


@pytest.mark.subprocess
@needs_fifo
def test_sweep_whose_base_is_a_fifo_returns_at_once_with_exit_2(tmp_path):
    (tmp_path / "s.toml").write_text(SWEEP)
    os.mkfifo(tmp_path / "base.toml")
    p = _cli("sweep", "s.toml", "--serial", "-o", "r.csv", cwd=tmp_path, timeout=120)
    _one_line_error(p, "base", "named pipe (FIFO)")
    assert not (tmp_path / "r.csv").exists()


# -- 3. a sweep replaces only its own results; a torn journal line stays apart ----------
def test_sweep_does_not_replace_an_unrelated_file_without_force(tmp_path):
    from mascot.sweep.run import run_sweep

    p = _sweep(tmp_path)
    data = tmp_path / "data.csv"
    data.write_text("someone else's table\n")
    with pytest.raises(UsageError, match="--force") as info:
        run_sweep(p, data, serial=True)
    assert info.value.option == "-o" and data.read_text() == "someone else's table\n"
    assert not (tmp_path / "data.csv.cases.jsonl").exists()
    first = run_sweep(p, data, serial=True, force=True)
    assert first["ran"] == 2 and data.read_text().startswith("network.leakage,case,")
    again = run_sweep(p, data, serial=True)  # its own results (journal beside it): a resume, no --force
    assert again["ran"] == 0 and again["skipped"] == 2


@pytest.mark.subprocess
@pytest.mark.slow
def test_sweep_cli_force_option(tmp_path):
    p = _sweep(tmp_path)
    (tmp_path / "data.parquet").write_bytes(b"not parquet")
    r = _cli("sweep", p.name, "-o", "data.parquet", "--serial", cwd=tmp_path)
    _one_line_error(r, "-o", "--force")
    assert (tmp_path / "data.parquet").read_bytes() == b"not parquet"
    r = _cli("sweep", p.name, "-o", "data.parquet", "--serial", "--force", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["cases"] == 2
    assert (tmp_path / "data.parquet").read_bytes()[:4] == b"PAR1"


def test_a_torn_journal_line_is_ended_before_the_next_row(tmp_path):
    from mascot.sweep.journal import read_journal
    from mascot.sweep.run import run_sweep

    p = _sweep(tmp_path)
    out = tmp_path / "r.csv"
    run_sweep(p, out, serial=True)
    journal = tmp_path / "r.csv.cases.jsonl"
    lines = journal.read_text().splitlines()
    assert len(lines) == 2
    torn = lines[1][: len(lines[1]) // 2]
    journal.write_text(lines[0] + "\n" + torn)  # a crash cut the second row: no newline at the end
    again = run_sweep(p, out, serial=True)
    assert again["ran"] == 1 and again["skipped"] == 1
    text = journal.read_text()
    assert text.endswith("\n") and text.splitlines()[1] == torn  # the torn line kept apart, on its own
    assert len(read_journal(journal)) == 2  # the rerun row is whole
    assert run_sweep(p, out, serial=True)["ran"] == 0
