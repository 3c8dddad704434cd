"""Tests of the compiled Rosenbrock method (simulate/compiled/templates/rosenbrock_*.h and sparse_lu.h, joined
into mascot_ros.h; mascot.simulate.compiled.jacobian_blocks).

References, each independent of the code under test: the compiled fixed-step RK4 at a fine
step (another algorithm, validated against the CasADi backend in tests/simulate/compiled/test_backend.py); the
closed-form solution of a scalar linear stiff problem (Prothero-Robinson); CasADi's own
jacobian of the closed loop's network-wide ``rhs``; the evaluation counts the algorithm
implies (one Jacobian per accepted step, one factorisation per attempt, s - 1 stage
evaluations per attempt plus one at each accepted step's end).
"""

from __future__ import annotations

import json
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mascot.simulate.compiled.build_cache import cached_build
from mascot.codegen.toolchain import compiler
from mascot.simulate.compiled.simulator_process import ROSENBROCK, run_simulator
from mascot.simulate.compiled.backend import simulate_c
from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
from mascot.design.loader import load_design
from mascot.symbolic.closed_loop import build_closed_loop
from _prothero import prothero_robinson_sim


pytestmark = pytest.mark.build




@pytest.fixture(scope="module")
def paper():
    return load_design(None)


@pytest.fixture(scope="module")
def project(paper):
    return cached_build(paper)


def _scaled(w: np.ndarray, ref: np.ndarray) -> float:
    """max |w - ref| / max |ref| (the benchmark's error, relative to the trajectory's scale)."""
    assert w.shape == ref.shape and np.all(np.isfinite(w))
    return float(np.abs(w - ref).max() / np.abs(ref).max())


def test_paper_short_horizon_agrees_with_fine_rk4(paper, project, tmp_path) -> None:
    """0.5 s of the paper example (the fast start: HODO transient and RBF pulses) at rtol 1e-8.

    Tolerance: the error control keeps every step's local error (of the embedded 4th-order
    solution, which over-estimates the 5th-order step's) below rtol relative to the state;
    the loop is contractive (every eigenvalue of J has Re <= -0.2 1/s), so over 0.5 s the
    global error stays of the order of rtol times the state scale (measured: 0.29 rtol).
    We allow 10 rtol. The reference, RK4 at h = 3.125e-6 s, differs from RK4 at twice that
    step by 1.9e-9 of the scale, so its own error (order 4) is about 1e-10.
    """
    inputs = write_inputs(tmp_path / "inputs.bin", runtime_inputs(paper))
    exe = project / "mascot_sim"
    ref, _ = run_simulator(exe, tmp_path / "ref.bin", 1e-3 / 320, 320, 500, inputs=inputs)
    rtol = 1e-8
    ros, _ = run_simulator(exe, tmp_path / "ros.bin", 1e-3, 1, 500, rtol=rtol, atol=1e-2 * rtol, inputs=inputs,
                           method="rodas5p")
    assert ros.status == 0 and ros.w.shape == ref.w.shape
    assert np.array_equal(ros.w[0], ref.w[0])
    assert _scaled(ros.w, ref.w) <= 10 * rtol
    assert ros.evals < ref.evals / 10  # 5946 against 640000 here


def test_simulate_c_runs_rodas5p(paper) -> None:
    loop = build_closed_loop(paper)
    res = simulate_c(paper, 0.2, 1e-3, output_step=1e-3, loop=loop, method="rodas5p")
    ref = simulate_c(paper, 0.2, 1e-3 / 80, output_step=1e-3, loop=loop)
    assert res.method == "rodas5p" and not res.diverged and res.w.shape == ref.w.shape == (201, loop.size)
    assert _scaled(res.w, ref.w) <= 1e-7
    assert np.allclose(res.u, ref.u, rtol=0, atol=1e-6 * np.abs(ref.u).max())


# A scalar linear stiff problem (Prothero-Robinson, tests/support/_prothero.py), lam = -1e4.
_LAMBDA = -1.0e4


@pytest.fixture(scope="module")
def prothero_robinson(tmp_path_factory) -> Path:
    return prothero_robinson_sim(tmp_path_factory.mktemp("pr"), _LAMBDA)


def _pr_runs(exe: Path, tmp: Path, method: str) -> tuple[np.ndarray, np.ndarray]:
    """(steps, max error over the 0.1 s samples of [0, 10] s) for rtol = atol = 1e-5 ... 1e-9."""
    t = np.arange(101) * 0.1
    steps, errs = [], []
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        raw, _ = run_simulator(exe, tmp / "pr.bin", 0.1, 1, 100, rtol=rtol, atol=rtol, method=method)
        assert raw.status == 0 and raw.w.shape == (101, 1)
        steps.append(raw.steps)
        errs.append(np.abs(raw.w[:, 0] - np.sin(t)).max())
    return np.array(steps, dtype=float), np.array(errs)


@pytest.mark.parametrize("method, order", [("rodas5p", 5), ("rodas4p2", 4), ("ros34pw2", 3)])
def test_scalar_stiff_problem_converges_at_the_method_order(prothero_robinson, tmp_path, method, order) -> None:
    """Prothero-Robinson with h |lam| from 1e3 to 1e4: stiff throughout (the classical test of order reduction).

    Every sample's error, the continuous extension's included, falls with rtol (at least 5x per decade)
    and against the steps taken with slope -order (measured: -5.1, -5.1, -3.1), within [-order - 1.5,
    -order + 0.5].
    """
    steps, errs = _pr_runs(prothero_robinson, tmp_path, method)
    assert np.all(errs[:-1] / errs[1:] >= 5), errs
    slope = np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert -order - 1.5 <= slope <= -order + 0.5, (slope, steps, errs)
    assert errs[-1] <= 1e-6


def test_rodas4_shows_order_reduction_on_prothero_robinson(prothero_robinson, tmp_path) -> None:
    """Why rodas4 was not chosen: without the Prothero-Robinson conditions it falls to about order 2 here
    (measured slope -1.7; 14290 steps at rtol 1e-9 against 122 for rodas5p)."""
    steps, errs = _pr_runs(prothero_robinson, tmp_path, "rodas4")
    ref_steps, _ = _pr_runs(prothero_robinson, tmp_path, "rodas5p")
    assert np.polyfit(np.log(steps), np.log(errs), 1)[0] > -3
    assert steps[-1] > 20 * ref_steps[-1]


def _jacobian_harness(project: Path, tmp: Path) -> Path:
    src = tmp / "jac_harness.c"
    src.write_text(r"""
#define MASCOT_SIM_LIBRARY
#define MASCOT_SIM_ROS
#include "mascot_sim.c"
int main(int argc, char** argv) { /* reads t, w[NW] (doubles); prints J (CSR triplets) and f_t */
  static mascot_sim_work k;
  static mascot_ros_sys S;
  static casadi_real w[NW];
  double t;
  int i, q;
  FILE* f = argc > 1 ? fopen(argv[1], "rb") : NULL;
  if (!f || fread(&t, sizeof t, 1, f) != 1 || fread(w, sizeof(double), NW, f) != NW) return 2;
  fclose(f);
  k.x0 = mascot_net_x0;
  k.p = mascot_net_p;
  if (mascot_ros_setup(&S) || mascot_ros_jacobian(t, w, &S, &k)) return 3;
  printf("%d %d %d\n", S.n, S.nnz, S.fnnz);
  for (i = 0; i < S.n; ++i)
    for (q = S.jp[i]; q < S.jp[i + 1]; ++q) printf("%d %d %.17g\n", i, S.jj[q], S.jv[q]);
  for (i = 0; i < S.n; ++i) printf("%.17g\n", S.ft[i]);
  mascot_ros_free(&S);
  return 0;
}
""")
    exe = tmp / "jac_harness"
    sources = [str(p) for p in sorted(project.glob("mascot_ctrl*.c"))] + [str(project / "mascot_model.c")]
    subprocess.run([*compiler().split(), "-O2", "-std=c99", "-ffp-contract=off", "-Dcasadi_real=double",
                    "-DMASCOT_REAL_DOUBLE", f"-I{project}", str(src), *sources, "-lm", "-o", str(exe)],
                   check=True, capture_output=True)
    return exe


@pytest.mark.subprocess
@pytest.mark.slow
def test_c_jacobian_equals_casadi_jacobian_of_the_closed_loop(paper, project, tmp_path) -> None:
    import casadi as ca

    loop = build_closed_loop(paper)
    t, w = ca.SX.sym("t"), ca.SX.sym("w", loop.size)
    rhs = loop.rhs(t, w)
    ref = ca.Function("ref", [t, w], [ca.jacobian(rhs, w), ca.jacobian(rhs, t)])
    exe = _jacobian_harness(project, tmp_path)
    rng = np.random.default_rng(7)
    for _ in range(4):
        tt = rng.uniform(0.0, 20.0)
        ww = loop.w0 + rng.normal(size=loop.size) * (1.0 + np.abs(loop.w0))
        (tmp_path / "in.bin").write_bytes(struct.pack("<d", tt) + ww.astype("<f8").tobytes())
        out = subprocess.run([str(exe), str(tmp_path / "in.bin")], capture_output=True, text=True,
                             check=True).stdout.splitlines()
        n, nnz, fnnz = map(int, out[0].split())
        assert n == loop.size and fnnz >= nnz
        Jc = np.zeros((n, n))
        for line in out[1:1 + nnz]:
            r, c, v = line.split()
            Jc[int(r), int(c)] = float(v)
        ft = np.array([float(v) for v in out[1 + nnz:1 + nnz + n]])
        J, Ft = (np.asarray(x) for x in ref(tt, ww))
        assert np.abs(Jc - J).max() <= 1e-12 * np.abs(J).max()
        assert np.abs(ft - Ft.ravel()).max() <= 1e-12 * max(1.0, np.abs(Ft).max())
        assert np.all((J != 0) <= (Jc != 0) | (J == 0))


@pytest.mark.subprocess
def test_evaluation_counts_are_reported(paper, project, tmp_path) -> None:
    """The simulator's exit summary: evals, jacobians, factorizations, rejected, nonzeros."""
    inputs = write_inputs(tmp_path / "inputs.bin", runtime_inputs(paper))
    exe = project / "mascot_sim"
    stages = {"rodas5p": 8, "rodas4p2": 6, "rodas4": 6, "ros34pw2": 4}
    assert set(stages) == set(ROSENBROCK)
    for method, s in stages.items():
        raw, _ = run_simulator(exe, tmp_path / "c.bin", 1e-3, 1, 100, rtol=1e-6, atol=1e-8, inputs=inputs,
                               method=method)
        c = raw.counts
        assert raw.status == 0 and c["jacobians"] == raw.steps
        assert c["factorizations"] == raw.steps + c["rejected"]
        # f(0), the initial-step probe, s - 1 stages per attempt, f at the end of every accepted step
        assert raw.evals == 2 + (s - 1) * c["factorizations"] + raw.steps
        assert 0 < c["jacobian_nonzeros"] <= c["lu_nonzeros"] < build_closed_loop(paper).size ** 2
    rk4, _ = run_simulator(exe, tmp_path / "r.bin", 1e-4, 10, 10, inputs=inputs)
    assert rk4.evals == 4 * rk4.steps == 400 and rk4.counts == {}
    bad = subprocess.run([str(exe), str(tmp_path / "x.bin"), "1e-3", "1", "10", "1e6", "0", "1e-6", "1e-8", "euler"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown METHOD euler" in bad.stderr


@pytest.mark.slow
def test_cli_simulate_c_rodas5p(capsys, tmp_path) -> None:
    from mascot.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--backend", "c", "--method", "rodas5p", "--t-final", "0.2", "--no-lyapunov", "--json",
              "--out", str(tmp_path / "sim")])
    out, err = capsys.readouterr()
    assert int(exc.value.code or 0) == 0, err
    doc = json.loads(out)
    assert "rodas5p" in json.dumps(doc)
    traj = np.load(tmp_path / "sim" / "trajectory.npz", allow_pickle=False)
    assert traj["w"].shape[0] == 201
