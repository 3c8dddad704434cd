"""Signals read from the run's file on demand (issue 32: output at the cost of its bytes).

A signals-only compiled run (``simulate_c(states=False)``) no longer reads its samples into
memory: y, z¹ and u are :class:`RawBlock` s over the file, and the passes over them (the
metrics, ``trajectory.npz``, the figures' samples) read it chunk by chunk. The references
here are independent of the chunking: the eager reader of the same file (one read, views),
and the whole-array formulas (numpy over every sample at once) of the metrics and the
summary's bands. The chunks are made small (a few records) so that every pass crosses many
chunk boundaries, and the run's time grid is not a multiple of them.
"""

from __future__ import annotations

import gc
import pickle
from pathlib import Path

import numpy as np
import pytest

import mascot.simulate.compiled.raw_trajectory as raw_trajectory
from mascot.design.loader import load_design
from mascot.simulate.agent_selection import error_bands
from mascot.simulate.compiled.backend import SIGNALS_ONLY, simulate_c
from mascot.simulate.compiled.build_cache import cached_build
from mascot.simulate.compiled.raw_trajectory import RawBlock, read_raw
from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
from mascot.simulate.compiled.simulator_process import run_simulator
from mascot.simulate.figure_samples import figure_samples
from mascot.simulate.metrics import compute_metrics
from mascot.simulate.trajectory import save_npz, sample_chunks
from mascot.symbolic.closed_loop import build_closed_loop

pytestmark = pytest.mark.build

RECORD = 1 + 12 + 12 + 3 + 12  # t, u, y, y^d, z1 of the paper example's four agents (m = s = 3)


@pytest.fixture(scope="module")
def paper():
    return load_design(None)


@pytest.fixture(scope="module")
def setup(paper):
    return build_closed_loop(paper, "tracking"), cached_build(paper, variant="tracking")


@pytest.fixture
def small_chunks(monkeypatch):
    """Seven records a chunk: 301 samples cross 43 chunk boundaries."""
    monkeypatch.setattr(raw_trajectory, "CHUNK_BYTES", 7 * 8 * RECORD)


def _raw_file(paper, project, folder: Path) -> Path:
    inputs = write_inputs(folder / "inputs.bin", runtime_inputs(paper))
    out = folder / "traj.bin"
    run_simulator(project / "mascot_sim", out, 1e-4, 10, 300, inputs=inputs, signals=SIGNALS_ONLY, shape=(4, 3))
    return out


def test_a_lazy_read_gives_the_eager_values(paper, setup, tmp_path, small_chunks) -> None:
    path = _raw_file(paper, setup[1], tmp_path)
    eager, lazy = read_raw(path, N=4, m=3), read_raw(path, N=4, m=3, lazy=True)
    assert lazy.y.chunk_rows == 7 and lazy.t.shape == (301,) and lazy.y.shape == (301, 12)
    for name in ("t", "u", "y", "yd", "z1"):
        a, b = getattr(eager, name), getattr(lazy, name)
        assert isinstance(b, RawBlock) and b.shape == a.shape and b.ndim == a.ndim and len(b) == len(a)
        assert np.array_equal(np.asarray(b), a)
        for key in (slice(5, 40), slice(3, 300, 11), slice(None, None, -1), 0, -1, 150, (slice(2, 9), 0)):
            if name == "t" and isinstance(key, tuple):
                continue
            assert np.array_equal(b[key], a[key]), (name, key)
    shaped = lazy.y.head(200, (4, 3))
    assert shaped.shape == (200, 4, 3) and np.array_equal(shaped[190:], eager.y[190:200].reshape(10, 4, 3))
    assert np.array_equal(pickle.loads(pickle.dumps(lazy.z1)), eager.z1)  # the values travel, not the file
    with pytest.raises(IndexError):
        lazy.u[301]
    with pytest.raises(ValueError):
        lazy.y.head(302)


def test_the_passes_over_a_lazy_run_give_the_whole_array_values(paper, setup, small_chunks) -> None:
    loop, project = setup
    kw = dict(variant="tracking", loop=loop, project=project, output_step=1e-3)
    run = simulate_c(paper, 0.3, 1e-4, states=False, **kw)
    assert isinstance(run.y, RawBlock) and run.y.shape == (301, 4, 3)
    y, yd, z1, u = (np.asarray(a) for a in (run.y, run.yd, run.z1, run.u))
    parts = list(sample_chunks(run.y, run.z1, run.u))
    assert len(parts) == 43 and parts[-1] == slice(294, 301)
    m = compute_metrics(run)
    # the whole-array definitions of simulate/metrics.py, at once over every sample
    window = run.t >= m.window[0] - 1e-12 * max(1.0, abs(run.t[-1]))
    assert m.amplitude == np.abs(yd).max()
    assert np.array_equal(m.tracking_error_final, np.abs(y[window] - yd[window, None, :]).max(axis=(0, 2)))
    assert np.array_equal(m.consensus_error_final, np.abs(z1[window]).max(axis=(0, 2)))
    assert np.array_equal(m.peak_input, np.abs(u).max(axis=(0, 2)))

    samples = figure_samples(run, [1], m)  # one agent drawn: the summary's bands over all four
    assert set(samples.agents) >= {1, *samples.worst.values()}
    assert np.array_equal(samples.bands["tracking"], error_bands(y - yd[:, None, :]))
    assert np.array_equal(samples.bands["consensus"], error_bands(z1))
    k = samples.position(1)
    assert np.array_equal(samples.result.y[:, k], y[:, 1]) and np.array_equal(samples.result.u[:, k], u[:, 1])
    assert samples.result.y.shape == (301, len(samples.agents), 3)


def test_a_lazy_run_writes_the_bytes_of_its_values(paper, setup, tmp_path, small_chunks) -> None:
    from dataclasses import replace

    loop, project = setup
    run = simulate_c(paper, 0.3, 1e-4, states=False, variant="tracking", loop=loop, project=project)
    held = replace(run, y=np.asarray(run.y), z1=np.asarray(run.z1), u=np.asarray(run.u))
    for precision in ("float64", "float32"):
        a = save_npz(run, tmp_path / f"lazy-{precision}.npz", {"k": 1}, precision=precision)
        b = save_npz(held, tmp_path / f"held-{precision}.npz", {"k": 1}, precision=precision)
        assert a.read_bytes() == b.read_bytes()


def test_the_file_lives_as_long_as_the_signals(paper, setup) -> None:
    loop, project = setup
    run = simulate_c(paper, 0.05, 1e-4, states=False, variant="tracking", loop=loop, project=project)
    folder = run.y.path.parent  # the run's own temporary folder
    assert (folder / "traj.bin").is_file()
    keep = run.u
    del run
    gc.collect()
    assert (folder / "traj.bin").is_file() and np.asarray(keep).shape[0] == 51  # u still reads
    del keep
    gc.collect()
    assert not folder.exists()


@pytest.mark.parametrize("every", [1, 7, 300, 1000])
def test_a_run_without_states_records_the_audited_samples_states(paper, setup, every) -> None:
    """``mascot_sim -a k``: w at samples 0, k, 2k, ... and the last, the samples ``thin_for_audit`` takes from w."""
    loop, project = setup
    kw = dict(variant="tracking", loop=loop, project=project)
    full = simulate_c(paper, 0.3, 1e-4, **kw)
    light = simulate_c(paper, 0.3, 1e-4, states=False, states_every=every, **kw)
    t, w, (k, K) = light.audit_samples
    keep = np.unique(np.r_[np.arange(0, full.t.size, every), full.t.size - 1])  # 0, k, 2k, ... and the last
    assert (k, K) == (every, 301) and np.array_equal(t, full.t[keep]) and np.array_equal(w, full.w[keep])
    assert simulate_c(paper, 0.3, 1e-4, states=False, **kw).audit_samples is None


def test_a_run_started_ahead_records_the_audited_samples_states(paper, setup) -> None:
    """``start_c(..., states_every=k)``, finished by ``simulate_c(started=...)``: the samples of the run in one call."""
    from mascot.simulate.compiled.backend import start_c

    loop, project = setup
    kw = dict(variant="tracking", loop=loop, project=project)
    once = simulate_c(paper, 0.3, 1e-4, states=False, states_every=7, **kw).audit_samples
    started = start_c(paper, 0.3, 1e-4, project=project, states=False, states_every=7)
    ahead = simulate_c(paper, 0.3, 1e-4, states=False, states_every=7, started=started, **kw).audit_samples
    assert ahead[2] == once[2] == (7, 301) and np.array_equal(ahead[0], once[0]) and np.array_equal(ahead[1], once[1])
    other = start_c(paper, 0.3, 1e-4, project=project, states=False, states_every=7)
    with pytest.raises(ValueError, match="the started run has other options than this call"):
        simulate_c(paper, 0.3, 1e-4, states=False, states_every=3, started=other, **kw)


def test_a_stopped_run_keeps_the_audited_states_before_its_stop(paper, setup) -> None:
    loop, project = setup
    kw = dict(variant="tracking", loop=loop, project=project, state_limit=20000.0)  # stops mid-run (test_signals_only)
    full = simulate_c(paper, 0.5, 1e-4, **kw)
    light = simulate_c(paper, 0.5, 1e-4, states=False, states_every=3, **kw)
    t, w, (k, K) = light.audit_samples
    assert light.diverged and K == light.t.size == full.t.size < 501
    assert np.array_equal(t, full.t[::3]) and np.array_equal(w, full.w[::3])  # the bad sample is not among them
    with pytest.raises(ValueError, match="states_every"):
        simulate_c(paper, 0.5, 1e-4, states_every=3, **kw)  # a run with its states has them all


def test_figure_samples_hold_what_they_were_asked_for(paper, setup) -> None:
    loop, project = setup
    run = simulate_c(paper, 0.05, 1e-4, states=False, variant="tracking", loop=loop, project=project)
    samples = figure_samples(run, [2])  # no metrics: no bands, only agent 3
    assert samples.agents == (2,) and samples.bands == {} and samples.result.y.shape == (51, 1, 3)
    assert figure_samples(samples) is samples
    with pytest.raises(ValueError, match="agent 1 is not among the agents these samples hold"):
        samples.position(0)
