"""Tests of mascot.simulate.control_systems: the closed loop, controllers and plants as python-control systems.

References, each independent of the export under test:

- mascot's own simulation (``simulate_design``, python backend), twice: what ``mascot
  simulate`` runs by default (RK4 at the design's step 1e-4 s, the reference backend of
  docs/simulation.md) and CVODES (rtol 1e-8, atol 1e-10). Measured here over the same
  2 s, RK4 at 1e-4 s is within 7.4e-10 (y) and 2.9e-9 (u) relative of RK4 at 1e-5 s and CVODES
  within 2.5e-8 and 4.9e-8, so a 1e-6 bound tests the export, not the references;
- the closed loop mascot simulates, ``build_closed_loop`` (its own assembly of the
  controllers and plants: rhs and signals);
- ``control.interconnect`` of the exported per-agent controllers and plants, wired in this
  file from the design's adjacency and pinning (:func:`wired`);
- designs edited in their TOML text (the gain factors of ``params``), and hand counts.

python-control is used through its public API only (``dynamics``, ``output``,
``input_output_response``, ``interconnect``).
"""

from __future__ import annotations

import time

import control
import numpy as np
import pytest

from mascot.kernel.errors import UsageError
from mascot.design.loader import default_design_text, load_design, loads_design
from mascot.simulate.backends import simulate_design
from mascot.simulate.system_functions import gain_parameters, system_functions
from mascot.simulate.control_systems import initial_state, to_control
from mascot.symbolic.closed_loop import build_closed_loop
from mascot.symbolic.plant import disturbance_function
from _paths import ROOT

SMALL = sorted(p for p in [*ROOT.glob("examples/*.toml"), *ROOT.glob("tests/data/designs/*.toml")]
               if "ring1000" not in p.name)
SWITCHES = [(True, True), (False, False), (True, False), (False, True)]
#: python-control's solver at tight tolerances (solve_ivp through input_output_response).
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b|: the deviation relative to the signal's size over the run."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _yd(design, T: np.ndarray) -> np.ndarray:
    """y^d on the grid T, typed in from the paper's Section IV (not from the design's expressions)."""
    assert design.leader == ("sin(0.4*t + pi)", "cos(0.3*t + 0.5*pi)", "sin(0.5*t + 0.6*pi)")
    return np.array([np.sin(0.4 * T + np.pi), np.cos(0.3 * T + 0.5 * np.pi), np.sin(0.5 * T + 0.6 * np.pi)])


def wired(design, *, variant=None, observer=True, network=True, disturbances="design"):
    """control.interconnect of N exported controllers and N plants, wired by the design's graph.

    Agent i's controller reads its plant's x^1..x^n, the x^1 of every j with a_ij > 0 and,
    when h_i > 0, the external input yd; its plant reads u. Subsystems in the order plant 1,
    controller 1, plant 2, ..., so the states line up with the closed loop's w.
    """
    N, n, m, s = len(design.agents), design.system.order, design.system.dim, design.system.inputs
    A, h = np.asarray(design.graph.adjacency), np.asarray(design.graph.pinning)
    opts = dict(variant=variant, observer=observer, network=network)
    plants = [to_control(design, "plant", agent=i, disturbances=disturbances) for i in range(1, N + 1)]
    ctrls = [to_control(design, "controller", agent=i, **opts) for i in range(1, N + 1)]
    conns = []
    for i in range(1, N + 1):
        conns += [[f"controller{i}.x{q}", f"plant{i}.x{q}"] for q in range(1, n + 1)]
        conns.append([f"plant{i}.u", f"controller{i}.u"])
        conns += [[f"controller{i}.agent{j}_y", f"plant{j}.x1"] for j in range(1, N + 1) if j != i and A[i - 1, j - 1] > 0]
    inplist = [[f"controller{i}.yd[{k}]" for i in range(1, N + 1) if h[i - 1] > 0] for k in range(m)]
    inputs = [f"yd[{k}]" for k in range(m)]
    if disturbances == "inputs":
        for i in range(1, N + 1):
            for q in range(1, n + 1):
                inplist += [f"plant{i}.d{q}[{k}]" for k in range(m)]
                inputs += [f"agent{i}_d{q}[{k}]" for k in range(m)]
    outlist = [f"plant{i}.x1[{k}]" for i in range(1, N + 1) for k in range(m)]
    outlist += [f"controller{i}.u[{k}]" for i in range(1, N + 1) for k in range(s)]
    syslist = [sys for pair in zip(plants, ctrls) for sys in pair]
    net = control.interconnect(syslist, connections=conns, inplist=inplist, outlist=outlist, inputs=inputs,
                               name="wired")
    x0 = np.concatenate([initial_state(design, part, agent=i, **(opts if part == "controller" else {}))
                         for i in range(1, N + 1) for part in ("plant", "controller")])
    return net, x0


@pytest.fixture(scope="module")
def paper():
    return load_design()


@pytest.fixture(scope="module")
def references(paper):
    """mascot's own runs of the paper example over 2 s, by method (see the module docstring)."""
    return {method: simulate_design(paper, variant=None, observer=True, network=True, t_final=2.0, step=1e-4,
                                    output_step=1e-3, method=method).result for method in ("rk4", "cvodes")}


def _split(design, Y: np.ndarray):
    """(y, z1, u) as (K, N, m|s) from the closed loop's outputs (rows: every y_i, every z_i^1, every u_i)."""
    N, m, s = len(design.agents), design.system.dim, design.system.inputs
    Y = Y.T
    return (Y[:, :N * m].reshape(-1, N, m), Y[:, N * m:2 * N * m].reshape(-1, N, m),
            Y[:, 2 * N * m:].reshape(-1, N, s))


@pytest.mark.slow
def test_paper_closed_loop_input_output_response_matches_mascot_simulate(paper, references):
    """The done-when of issue 31: LSODA through python-control vs mascot's runs, 1e-6 relative in y and u."""
    T = references["rk4"].t
    loop = to_control(paper)  # y^d as the input yd
    start = time.perf_counter()
    r = control.input_output_response(loop, T, _yd(paper, T), initial_state(paper), solve_ivp_method="LSODA",
                                      solve_ivp_kwargs=TIGHT)
    wall = time.perf_counter() - start
    y, z1, u = _split(paper, r.outputs)
    for method, ref in references.items():
        dy, du, dz = _rel(y, ref.y), _rel(u, ref.u), _rel(z1, ref.z1)
        print(f"LSODA vs mascot {method}: y {dy:.2e}, u {du:.2e}, z1 {dz:.2e} relative; LSODA {wall:.2f} s")
        assert dy < 1e-6 and du < 1e-6 and dz < 1e-6, (method, dy, du, dz)
    # the leader inside (no input to interpolate), RK45
    inside = to_control(paper, leader="design")
    assert inside.ninputs == 0
    r = control.input_output_response(inside, T, np.zeros((0, T.size)), initial_state(paper),
                                      solve_ivp_method="RK45", solve_ivp_kwargs=TIGHT)
    y, _, u = _split(paper, r.outputs)
    dy, du = _rel(y, references["rk4"].y), _rel(u, references["rk4"].u)
    print(f"RK45 (leader inside) vs mascot rk4: y {dy:.2e}, u {du:.2e} relative")
    assert dy < 1e-6 and du < 1e-6, (dy, du)


@pytest.mark.slow
def test_interconnect_of_controllers_and_plants_reproduces_the_closed_loop(paper, references):
    """control.interconnect wired by the graph vs the exported closed loop: 1e-9 over 2 s (same solver)."""
    net, x0 = wired(paper)
    loop = to_control(paper)
    np.testing.assert_array_equal(x0, initial_state(paper))
    T = references["rk4"].t
    kw = dict(solve_ivp_method="LSODA", solve_ivp_kwargs=TIGHT, return_x=True)
    a = control.input_output_response(net, T, _yd(paper, T), x0, **kw)
    b = control.input_output_response(loop, T, _yd(paper, T), x0, **kw)
    y, _, u = _split(paper, b.outputs)
    N, m = 4, 3
    ya, ua = a.outputs[:N * m].T.reshape(-1, N, m), a.outputs[N * m:].T.reshape(-1, N, 3)
    dy, du, dx = _rel(ya, y), _rel(ua, u), _rel(a.states, b.states)
    print(f"interconnect vs closed loop: y {dy:.2e}, u {du:.2e}, states {dx:.2e} relative")
    assert dy <= 1e-9 and du <= 1e-9 and dx <= 1e-9, (dy, du, dx)
    # the wiring is not vacuous: a wrong neighbour changes the dynamics
    assert np.max(np.abs(net.dynamics(0.0, x0, _yd(paper, np.zeros(1))[:, 0]))) > 0


def _random_state(size: int, seed: int, w0: np.ndarray) -> np.ndarray:
    return w0 + np.random.default_rng(seed).normal(scale=0.5, size=size)


@pytest.mark.parametrize("path", SMALL, ids=lambda p: p.stem)
def test_every_design_variant_and_switch_matches_the_simulated_loop(path):
    """Export = build_closed_loop's rhs and signals (x0, dynamics, outputs), for both variants and switches.

    With the disturbances as inputs fed the design's d(t, x), and for the interconnection of
    the per-agent exports wired by the graph, the dynamics are the same again.
    """
    design = load_design(path)
    N, m = len(design.agents), design.system.dim
    for variant in ("as-printed", "tracking"):
        for observer, network in SWITCHES:
            opts = dict(variant=variant, observer=observer, network=network)
            cl = build_closed_loop(design, variant, observer=observer, network=network)  # no [[faults]]: nominal
            loop = to_control(design, **opts)
            x0 = initial_state(design, **opts)
            np.testing.assert_array_equal(x0, cl.w0)
            assert loop.nstates == cl.size and loop.ninputs == m and loop.noutputs == N * (2 * m + design.system.inputs)
            t, w = 0.37, _random_state(cl.size, 7, cl.w0)
            yd_t = np.array(cl.signals(t, w)[1]).ravel()
            dw = np.array(cl.rhs(t, w)).ravel()
            y, _, z1, u = (np.array(v).ravel() for v in cl.signals(t, w))
            np.testing.assert_array_equal(loop.dynamics(t, w, yd_t), dw)
            np.testing.assert_array_equal(loop.output(t, w, yd_t), np.concatenate([y, z1, u]))
            # disturbances as inputs, fed the design's own d_i(t, x_i): the same loop
            d_in = to_control(design, leader="design", disturbances="inputs", **opts)
            n = design.system.order
            d = np.concatenate([np.array(disturbance_function(design, a)(t, w[lay.x])).ravel()
                                for a, lay in zip(design.agents, cl.layout)])
            assert d_in.ninputs == N * n * m
            np.testing.assert_allclose(d_in.dynamics(t, w, d), dw, rtol=1e-13, atol=1e-12 * np.max(np.abs(dw)))
            # the interconnection of the per-agent exports (small designs; see test_ring_1000)
            if observer == network:
                net, xw = wired(design, **opts)
                np.testing.assert_array_equal(xw, cl.w0)
                np.testing.assert_array_equal(net.dynamics(t, w, yd_t), dw)
                np.testing.assert_array_equal(net.output(t, w, yd_t), np.concatenate([y, u]))
                net_d, _ = wired(design, disturbances="inputs", **opts)
                np.testing.assert_allclose(net_d.dynamics(t, w, np.concatenate([yd_t, d])), dw, rtol=1e-13,
                                           atol=1e-12 * np.max(np.abs(dw)))


@pytest.mark.slow
def test_ring_1000_exports_without_interconnect():
    """The 1000-agent ring exports (its closed loop: 36,000 states), equal to build_closed_loop.

    Not wired with control.interconnect here: python-control settles the static signals of
    2000 subsystems by up to 2001 passes over all of them per evaluation.
    """
    design = load_design(ROOT / "examples" / "uav_ring1000.toml")
    cl = build_closed_loop(design)
    loop = to_control(design)
    assert loop.nstates == 36000 and loop.state_labels[-1] == "agent1000.alpha_bar1[2]"
    w = _random_state(cl.size, 3, cl.w0)
    yd = np.array(cl.signals(0.2, w)[1]).ravel()
    np.testing.assert_array_equal(loop.dynamics(0.2, w, yd), np.array(cl.rhs(0.2, w)).ravel())


def test_names_and_sizes_counted_by_hand(paper):
    """Section IV: N = 4, n = 2, m = s = 3, r = 2, ι = 7; agent 1 pinned, neighbours 2 and 3 (Fig. 2)."""
    loop = to_control(paper)
    per_agent = ([f"x{q}[{k}]" for q in (1, 2) for k in range(3)] + [f"eta2[{j}]" for j in range(6)]
                 + [f"W2[{j}]" for j in range(21)] + [f"alpha_bar1[{k}]" for k in range(3)])
    assert list(loop.state_labels) == [f"agent{i}.{s}" for i in range(1, 5) for s in per_agent]
    assert list(loop.input_labels) == ["yd[0]", "yd[1]", "yd[2]"]
    assert list(loop.output_labels) == [f"agent{i}_{v}[{k}]" for v in ("y", "z1", "u") for i in range(1, 5)
                                        for k in range(3)]
    c1, c2 = to_control(paper, "controller", agent=1), to_control(paper, "controller", agent=2)
    assert list(c1.input_labels) == ([f"x{q}[{k}]" for q in (1, 2) for k in range(3)]
                                     + [f"agent{j}_y[{k}]" for j in (2, 3) for k in range(3)]
                                     + [f"yd[{k}]" for k in range(3)])
    assert list(c2.input_labels)[6:] == [f"agent1_y[{k}]" for k in range(3)]  # a2j = 1 for j = 1 only, h2 = 0
    assert list(c1.state_labels) == per_agent[6:] and list(c1.output_labels) == ["u[0]", "u[1]", "u[2]"]
    p3 = to_control(paper, "plant", agent=3, disturbances="inputs")
    assert list(p3.input_labels) == [f"u[{k}]" for k in range(3)] + [f"d{q}[{k}]" for q in (1, 2) for k in range(3)]
    assert list(p3.output_labels) == list(p3.state_labels) == per_agent[:6]
    assert p3.params == {} and loop.params == gain_parameters(paper)
    assert to_control(paper, observer=False, network=False).nstates == 4 * 9
    assert set(gain_parameters(paper, observer=False, network=False)) == {"C1_scale", "C2_scale", "Upsilon1_scale"}


def _edited(text: str, *pairs: tuple[str, str]):
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return loads_design(text)


def test_params_equal_designs_edited_in_their_text(paper):
    """Each gain factor equals the design with that gain multiplied in its TOML text."""
    text = default_design_text()
    cases = [
        ({"C2_scale": 2.0}, [("C = [100, 200]", "C = [100, 400]")]),
        ({"C1_scale": 0.5, "Upsilon1_scale": 3.0}, [("C = [100, 200]", "C = [50, 200]"),
                                                    ("filter_time_constants = [0.01]", "filter_time_constants = [0.03]")]),
        # ω = 2: k^{21} -> 2 k^{21}, k^{22} -> 4 k^{22} (module docstring)
        ({"observer2_bandwidth": 2.0}, [("gains = [[100, 100]]", "gains = [[200, 400]]")]),
        ({"Gamma2_scale": 1.5, "lambda2_scale": 4.0}, [("learning_gain = 10.0", "learning_gain = 15.0"),
                                                       ("leakage = 2.0", "leakage = 8.0")]),
    ]
    loop = to_control(paper)
    w = _random_state(144, 11, initial_state(paper))
    u = np.array([0.1, -0.2, 0.3])
    base = loop.dynamics(0.4, w, u)
    for params, edits in cases:
        other = _edited(text, *edits)
        expected = to_control(other).dynamics(0.4, w, u)
        got = loop.dynamics(0.4, w, u, params=params)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9, err_msg=str(params))
        assert np.max(np.abs(got - base) / (np.abs(base) + 1e-300)) > 1e-3, params  # the factor did something
        # the starting values given to to_control, and the initial state that depends on them (ᾱ(0) = α(0))
        np.testing.assert_allclose(to_control(paper, params=params).dynamics(0.4, w, u), expected, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(initial_state(paper, params=params), initial_state(other), rtol=1e-14)
    np.testing.assert_array_equal(loop.dynamics(0.4, w, u), base)  # back to the defaults


def test_params_through_input_output_response(paper):
    """python-control's ``params`` of a response reach the export: C1_scale = 2 runs like C^1 = 200 I."""
    T = np.linspace(0.0, 0.05, 51)
    kw = dict(solve_ivp_method="RK45", solve_ivp_kwargs={"rtol": 1e-8, "atol": 1e-10})
    none, x0 = np.zeros((0, T.size)), initial_state(paper)
    loop = to_control(paper, variant="tracking", leader="design")
    runs = {c: control.input_output_response(loop, T, none, x0, params={"C1_scale": c}, **kw).outputs
            for c in (1.0, 2.0)}
    other = _edited(default_design_text(), ("C = [100, 200]", "C = [200, 200]"))
    edited = control.input_output_response(to_control(other, variant="tracking", leader="design"), T, none, x0,
                                           **kw).outputs  # from the same x0 (ᾱ(0) = α(0) depends on C^1)
    assert _rel(runs[2.0], edited) < 1e-9
    assert _rel(runs[2.0], runs[1.0]) > 1e-3


@pytest.mark.parametrize("kwargs, option", [
    (dict(part="network"), "part"),
    (dict(part="controller"), "agent"),
    (dict(part="plant", agent=5), "agent"),
    (dict(part="plant", agent=True), "agent"),
    (dict(agent=1), "agent"),
    (dict(variant="printed"), "variant"),
    (dict(leader="none"), "leader"),
    (dict(disturbances="input"), "disturbances"),
    (dict(params={"C3_scale": 2.0}), "params"),
    (dict(params={"C1_scale": -1.0}), "params"),
    (dict(params={"C1_scale": float("nan")}), "params"),
    (dict(params=[1.0]), "params"),
    (dict(name="a.b"), "name"),
])
def test_bad_arguments_are_one_line_usage_errors(paper, kwargs, option):
    with pytest.raises(UsageError) as err:
        to_control(paper, **kwargs)
    assert err.value.option == option and "\n" not in str(err.value)


def test_not_a_design_is_refused():
    with pytest.raises(UsageError) as err:
        system_functions("examples/jin2023_uav.toml")
    assert err.value.option == "design"
