"""The fast path of a sweep's runtime-only cases (issue 19): signals-only records, batched runs, the runtime plan.

References are independent of the code under test:

- the signals y, y^d, z^1 the compiled simulator writes (``-s y,yd,z1``) against the
  CasADi closed loop's ``outputs`` Function evaluated on the full state w of the same run;
- a batch of runs in one ``mascot_sim --batch`` process against the same runs started
  one by one;
- the runtime inputs the plan assembles against the loader's, from each case's own
  design text, and the plan's shared check columns against ``check_design`` of each case;
- a fast row against the full path of the same case (loader, check, ``simulate_c`` with
  the full state and CasADi's outputs).
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from mascot.simulate.compiled.build_cache import cached_build
from mascot.codegen.toolchain import have_compiler
from mascot.simulate.compiled.raw_trajectory import SIGNALS, read_raw
from mascot.simulate.compiled.simulator_process import BatchRun, run_batch, run_simulator
from mascot.simulate.compiled.runtime_inputs import runtime_inputs, write_inputs
from mascot.kernel.errors import DesignError
from mascot.design.loader import load_design, loads_design
from mascot.sweep import expand, loads_sweep
from mascot.sweep.builds import prepare_simulator
from mascot.sweep.rows import check_fields
from mascot.sweep.run import _fast_rows, run_case, run_cases
from mascot.sweep.runtime_plan import PROBE_START, plan_runtime
from mascot.verify.check import check_design

from _cache import build_cache
from _paths import ROOT

EXAMPLES = ROOT / "examples"
PHASES = EXAMPLES / "jin2023_uav_phases.toml"
needs_cc = pytest.mark.build

SWEEP = """
name = "t-fast"
base = "base.toml"
mode = "monte-carlo"
samples = 4
seed = 11
[[vary]]
key = "agents[1].parameters.ph2"
uniform = { low = 0.0, high = 6.283185307179586 }
[[vary]]
key = "agents_default.parameters.ph1"
uniform = { low = 0.0, high = 6.283185307179586 }
[[vary]]
key = "agents[3].initial_state"
values = [[0.1, -0.2, 0.3, 0.0, 0.0, 0.0], [0.5, 0.5, -0.5, 0.1, 0.0, 0.0]]
[[vary]]
key = "agents[1].initial_state[2]"
normal = { mean = 0.2, std = 0.1 }
[run]
what = "simulate"
t_final = 0.3
variant = "tracking"
backend = "c"
method = "rodas5p"
"""


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    with build_cache(tmp_path_factory.mktemp("fast-cache")) as root:
        yield root


@pytest.fixture(scope="module")
def paper():
    return load_design(PHASES)


@pytest.fixture(scope="module")
def project(paper):
    if not have_compiler():
        pytest.skip("no C compiler / make")
    return cached_build(paper, variant="tracking")


_PARAMS = "parameters = { ph1 = 0.0, ph2 = 0.0, ph3 = 0.0 }   # the disturbance phases, rad\n"


def _base_text() -> str:
    """examples/jin2023_uav_phases.toml with agents 2-4 taking their phases from [agents_default]
    (so that agents_default.parameters.ph1 lands in three agents' slots)."""
    text = PHASES.read_text()
    assert text.count(_PARAMS) == 4
    head, first, rest = text.partition(_PARAMS)
    text = head + first + rest.replace(_PARAMS, "")
    return text.replace("[[agents]]", "[agents_default]\n" + _PARAMS + "\n[[agents]]", 1)


def _cases(tmp_path, text: str = SWEEP):
    (tmp_path / "base.toml").write_text(_base_text())
    spec = loads_sweep(text)
    return spec, expand(spec, tmp_path / "s.toml")


@pytest.mark.slow
@needs_cc
def test_signal_records_equal_the_casadi_outputs_of_the_same_run(paper, project, tmp_path) -> None:
    from mascot.simulate.simulation import _outputs
    from mascot.symbolic.closed_loop import build_closed_loop

    N, m = len(paper.agents), paper.system.dim
    inputs = write_inputs(tmp_path / "in.bin", runtime_inputs(paper))
    raw, _ = run_simulator(project / "mascot_sim", tmp_path / "o.bin", 1e-4, 10, 300, inputs=inputs,
                           signals=("z1", "w", "y", "yd"), shape=(N, m))
    head = (tmp_path / "o.bin").read_bytes()[:72]
    version, = struct.unpack_from("<I", head, 8)
    record, = struct.unpack_from("<I", head, 52)
    bits, reserved = struct.unpack_from("<II", head, 64)
    assert (version, bits, reserved) == (3, SIGNALS["w"] | SIGNALS["y"] | SIGNALS["yd"] | SIGNALS["z1"], 0)
    assert record == 1 + raw.w.shape[1] + 2 * N * m + m
    K = raw.t.size
    y, yd, z1, _ = _outputs(build_closed_loop(paper, "tracking"), raw.t, raw.w, np.zeros((K, N * paper.system.inputs)))
    assert np.array_equal(raw.y.reshape(K, N, m), y)  # y_i = x_i^1: copied, exactly
    assert np.array_equal(raw.yd, yd)
    scale = np.abs(z1).max()
    assert scale > 1 and np.abs(raw.z1.reshape(K, N, m) - z1).max() <= 1e-14 * scale  # (16), two evaluation orders


@needs_cc
def test_a_signals_only_record_is_a_view_and_beside_w_a_copy(paper, project, tmp_path) -> None:
    N, m = len(paper.agents), paper.system.dim
    run_simulator(project / "mascot_sim", tmp_path / "o.bin", 1e-4, 10, 20, signals=("y", "z1"), shape=(N, m))
    raw = read_raw(tmp_path / "o.bin", N=N, m=m)
    assert raw.w is None and raw.u is None and raw.yd is None
    assert raw.y.shape == (21, N * m) and raw.y.base is not None  # a view of the one read
    with_w = read_raw(tmp_path / "o.bin", N=N, m=m)
    run_simulator(project / "mascot_sim", tmp_path / "w.bin", 1e-4, 10, 20, signals=("w", "y"), shape=(N, m))
    with_w = read_raw(tmp_path / "w.bin", N=N, m=m)
    assert with_w.y.flags.owndata and with_w.t.flags.owndata and with_w.w.base is not None
    with pytest.raises(DesignError, match="does not hold"):
        read_raw(tmp_path / "o.bin")  # y needs N and m to be split


@pytest.mark.subprocess
@needs_cc
def test_unknown_signals_are_refused(paper, project, tmp_path) -> None:
    import subprocess

    proc = subprocess.run([str(project / "mascot_sim"), "-s", "y,x9", str(tmp_path / "o.bin")], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and "unknown SIGNALS y,x9" in proc.stderr
    with pytest.raises(ValueError, match="unknown signals"):
        run_simulator(project / "mascot_sim", tmp_path / "o.bin", 1e-4, 10, 5, signals=("y", "v"), shape=(4, 3))


@needs_cc
def test_a_batch_equals_the_same_runs_started_one_by_one(paper, project, tmp_path) -> None:
    N, m = len(paper.agents), paper.system.dim
    base = runtime_inputs(paper)
    rng = np.random.default_rng(5)
    runs, alone = [], []
    for k, (method, sig) in enumerate([("rodas5p", ("y", "yd", "z1")), (None, None), ("rk45", ("w", "z1"))]):
        inp = type(base)(base.x0 + rng.normal(0, 0.05, base.x0.size), rng.uniform(0, 6, base.p.size), base.names)
        path = write_inputs(tmp_path / f"in{k}.bin", inp)
        tol = {"rtol": 1e-8, "atol": 1e-10, "method": method} if method else {}
        runs.append(BatchRun(tmp_path / f"b{k}.bin", 1e-4, 10, 200, path, signals=sig, **tol))
        alone.append(run_simulator(project / "mascot_sim", tmp_path / f"a{k}.bin", 1e-4, 10, 200, inputs=path,
                                   signals=sig, shape=(N, m), **tol)[0])
    runs.append(BatchRun(tmp_path / "bad.bin", 1e-4, 10, 200, tmp_path / "missing.bin"))  # an input that is not there
    got = run_batch(project / "mascot_sim", runs, tmp_path / "runs.txt", (N, m))
    assert [code for _, code in got] == [0, 0, 0, 2] and got[3][0] is None
    for (raw, _), ref in zip(got, alone):
        for name in ("t", "w", "u", "y", "yd", "z1"):
            a, b = getattr(raw, name), getattr(ref, name)
            assert (a is None) == (b is None) and (a is None or np.array_equal(a, b)), name
        assert raw.evals == ref.evals and raw.steps == ref.steps


def test_the_plan_puts_every_value_where_the_loader_does(tmp_path) -> None:
    spec, cases = _cases(tmp_path)
    assert all(set(c.runtime_keys) == set(c.values) for c in cases) and len({c.build for c in cases}) == 1
    plan = plan_runtime(cases[0].build, cases[0].runtime_keys)
    assert plan is not None and plan.shape == (4, 3)
    for c in cases:
        design = loads_design(c.text)  # the loader on the case's own design: the reference
        ref = runtime_inputs(design)
        got = plan.inputs(c.values)
        assert np.array_equal(got.x0, ref.x0) and np.array_equal(got.p, ref.p) and got.names == ref.names
        assert check_fields(check_design(design)) == plan.check  # the check reads no runtime key
    key = list(plan.keys).index("agents_default.parameters.ph1")
    at = sum(max(n, 1) for n in plan.lengths[:key])
    labels = [name for names in plan.names for name in names]
    assert sorted(labels[j] for j in plan.p_dest[plan.p_src == at]) == ["ph1"] * 3  # agents 2-4, not agent 1


@pytest.mark.parametrize("bad", [True, "0.5", float("nan"), math.inf, None, 10 ** 400, [0.1, 0.2], 1e13, -1e300, 1e-300])
def test_values_the_loader_would_question_leave_the_plan(tmp_path, bad) -> None:
    _, cases = _cases(tmp_path)
    plan = plan_runtime(cases[0].build, cases[0].runtime_keys)
    values = dict(cases[0].values)
    values["agents[1].parameters.ph2"] = bad
    assert plan.inputs(values) is None
    values = dict(cases[0].values)
    values["agents[3].initial_state"] = bad if isinstance(bad, list) else [bad] * 9
    assert plan.inputs(values) is None


def test_a_base_value_equal_to_a_probe_is_not_mistaken_for_a_slot() -> None:
    # agent 2's (unvaried) ph1 holds the first probe's value of the second key
    text = PHASES.read_text().replace(_PARAMS, "parameters = { ph1 = %r, ph2 = 0.0, ph3 = 0.0 }\n" % (PROBE_START + 0.5))
    text = text.replace("parameters = { ph1 = %r," % (PROBE_START + 0.5), "parameters = { ph1 = 0.0,", 1)
    keys = ("agents[1].parameters.ph1", "agents[1].parameters.ph2")
    plan = plan_runtime(text, keys)
    assert plan is not None
    values = {keys[0]: 1.25, keys[1]: -0.5}
    doc = text.replace("parameters = { ph1 = 0.0, ph2 = 0.0,", "parameters = { ph1 = 1.25, ph2 = -0.5,", 1)
    ref = runtime_inputs(loads_design(doc))  # the loader on the case's design
    got = plan.inputs(values)
    assert np.array_equal(got.p, ref.p) and PROBE_START + 0.5 in got.p
    assert plan_runtime(text, ("agents[1].parameters.nonesuch",)) is None  # not in the base design: no plan


@needs_cc
def test_fast_rows_equal_the_full_path(tmp_path) -> None:
    spec, cases = _cases(tmp_path)
    run = spec.run.model_dump()
    build = prepare_simulator(cases[0].build, run["variant"], cases[0].runtime_keys)
    fast = _fast_rows(cases, run, build)
    assert sorted(fast) == [c.index for c in cases]
    for c in cases:
        full = run_case(c, run, build)  # loader, check, simulate_c with the full state, CasADi outputs
        got = fast[c.index]
        for k in ("case", "verdict", "feasible", "kappa", "binding", "diverged", "backend", "error", "hash"):
            assert got[k] == full[k], k
        for k in ("tracking_error_percent", "consensus_error_percent"):
            assert got[k] == pytest.approx(full[k], rel=1e-12), k
    assert len({r["tracking_error_percent"] for r in fast.values()}) == len(cases)


@needs_cc
def test_a_diverging_or_odd_case_takes_the_full_path(tmp_path) -> None:
    text = SWEEP.replace('key = "agents[1].initial_state[2]"\nnormal = { mean = 0.2, std = 0.1 }',
                         'key = "agents[1].initial_state[2]"\nvalues = [0.2, 1e7, true]')
    text = text.replace('mode = "monte-carlo"\nsamples = 4\nseed = 11', 'mode = "grid"').replace(
        "uniform = { low = 0.0, high = 6.283185307179586 }", "values = [1.0]").replace(
        "values = [[0.1, -0.2, 0.3, 0.0, 0.0, 0.0], [0.5, 0.5, -0.5, 0.1, 0.0, 0.0]]",
        "values = [[0.1, -0.2, 0.3, 0.0, 0.0, 0.0]]")
    spec, cases = _cases(tmp_path, text)
    assert len(cases) == 3
    run = spec.run.model_dump()
    build = prepare_simulator(cases[0].build, run["variant"], cases[0].runtime_keys)
    rows = run_cases(cases, run, build)
    by_x = {c.values["agents[1].initial_state[2]"]: r for c, r in zip(cases, rows)}
    assert set(_fast_rows(cases, run, build)) == {c.index for c in cases if c.values["agents[1].initial_state[2]"]
                                                 == 0.2}
    assert by_x[1e7]["diverged"] is True and "state_limit" in by_x[1e7]["error"]  # the full path's message
    assert "initial_state" in by_x[True]["error"]  # the loader's error for a bool
    assert by_x[0.2]["error"] == "" and by_x[0.2]["diverged"] is False


def test_the_method_must_be_one_of_the_backend() -> None:
    with pytest.raises(DesignError, match=r"run\.method.*cvodes is not a method of the c backend"):
        loads_sweep(SWEEP.replace('method = "rodas5p"', 'method = "cvodes"'))
    with pytest.raises(DesignError, match=r"run\.method.*rodas5p is not a method of the python backend"):
        loads_sweep(SWEEP.replace('backend = "c"', 'backend = "python"'))


def test_a_c_only_method_without_a_compiler_is_refused_before_any_case(tmp_path, monkeypatch) -> None:
    import mascot.codegen.toolchain as build_mod
    from mascot.sweep import run_sweep

    monkeypatch.setattr(build_mod, "have_compiler", lambda: False)
    (tmp_path / "base.toml").write_text(_base_text())
    p = tmp_path / "s.toml"
    p.write_text(SWEEP.replace('backend = "c"', 'backend = "auto"'))
    with pytest.raises(DesignError, match=r"run\.method.*rodas5p runs on the c backend only"):
        run_sweep(p, tmp_path / "r.csv", serial=True)
    assert not (tmp_path / "r.csv").exists()


def test_a_metric_every_case_shares_is_said_not_drawn(tmp_path, monkeypatch) -> None:
    # a runtime-only Monte Carlo shares its build design's check: one kappa, not a one-bar histogram
    import matplotlib.figure

    from mascot.sweep.figure import summary_figure

    spec, cases = _cases(tmp_path)
    table = [{"kappa": -1399.0, "tracking_error_percent": 2.9 + 0.001 * k, "consensus_error_percent": 0.4 + 0.001 * k,
              "diverged": False, "error": ""} for k in range(len(cases))]
    seen = {}
    monkeypatch.setattr(matplotlib.figure.Figure, "suptitle", lambda self, text, **kw: seen.setdefault("title", text))
    real = matplotlib.figure.Figure.subplots

    def subplots(self, nrows=1, ncols=1, **kw):
        seen["panels"] = nrows * ncols
        return real(self, nrows, ncols, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "subplots", subplots)
    assert summary_figure(spec, cases, table, tmp_path / "f.png") is not None
    assert seen["panels"] == 2 and "κ (as printed) = -1399 in every case" in seen["title"]
    single = [dict(table[0])]  # one case: every metric is shared, so all are drawn as before
    assert summary_figure(spec, cases[:1], single, tmp_path / "g.png") is not None and seen["panels"] == 3
