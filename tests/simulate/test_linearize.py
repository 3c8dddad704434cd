"""Tests of mascot.simulate.linearize: the AD linearisation of the exported systems.

References, each independent of CasADi's differentiation:

- central finite differences of the exported system's ``dynamics`` and ``output``
  (python-control's public methods), written here (:func:`central`): step
  h = 1e-5 max(1, |z_j|), truncation error O(h²);
- python-control's own ``control.linearize`` (forward differences of step 1e-6): its
  accuracy is about 1e-6 relative for these smooth functions, so it is held to that;
- mascot's simulation (``simulate_design``) for the points of a trajectory;
- hand derivations: the equilibrium of ``tests/data/designs/scalar_n4.toml`` (below), whose
  closed loop is affine, so the linearisation reproduces its nonlinear run exactly; the
  update law (37)/(64) Ŵ̇ = Γ⁻¹(Φ ⊙ z − λŴ), whose Ŵ reaches the rest of the loop only
  through m combinations per agent, so −λ/Γ is a pole of multiplicity N m (ι − 1) at least.
"""

from __future__ import annotations


import control
import numpy as np
import pytest

from mascot.kernel.errors import UsageError
from mascot.design.loader import load_design
from mascot.simulate import linearize as lin_module
from mascot.simulate.backends import simulate_design
from mascot.simulate.control_systems import initial_state, to_control
from mascot.simulate.linearize import OperatingPoint, linearize, linearized_poles, operating_point
from _paths import ROOT



def central(fun, z0: np.ndarray, rows: int) -> np.ndarray:
    """∂fun/∂z at z0 by central differences, step 1e-5 max(1, |z_j|)."""
    J = np.zeros((rows, z0.size))
    for j in range(z0.size):
        h = 1e-5 * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (fun(zp) - fun(zm)) / (2 * h)
    return J


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| relative to max |b| (0 for empty matrices)."""
    return 0.0 if b.size == 0 else float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def paper():
    return load_design()


@pytest.mark.parametrize("part, agent, disturbances", [
    ("closed-loop", None, "design"), ("closed-loop", None, "inputs"), ("controller", 1, "design"),
    ("controller", 4, "design"), ("plant", 2, "inputs"),
])
def test_ad_equals_central_differences_and_control_linearize(paper, part, agent, disturbances):
    """At t = 0.5 s of the paper example's run: AD vs central differences 1e-6, vs control.linearize 1e-6."""
    opts = dict(part=part, agent=agent, disturbances=disturbances)
    point = operating_point(paper, 0.5, **opts)
    lin = linearize(paper, point, **opts)
    sys = to_control(paper, part, agent=agent, disturbances=disturbances)
    t, x, u = point.t, point.x, point.u
    ny = sys.noutputs
    fd = {"A": central(lambda z: sys.dynamics(t, z, u), x, sys.nstates),
          "B": central(lambda z: sys.dynamics(t, x, z), u, sys.nstates),
          "C": central(lambda z: sys.output(t, z, u), x, ny),
          "D": central(lambda z: sys.output(t, x, z), u, ny)}
    pc = control.linearize(sys, x, u, t=t, copy_names=True)
    for name, ref in fd.items():
        ad = getattr(lin, name)
        assert ad.shape == ref.shape
        e_fd, e_pc = _rel(ad, ref), _rel(ad, getattr(pc, name))
        print(f"{part} {agent} {name} {ad.shape}: AD vs central FD {e_fd:.1e}, vs control.linearize {e_pc:.1e}")
        assert e_fd < 1e-6 and e_pc < 1e-6, (name, e_fd, e_pc)
    assert np.max(np.abs(lin.A)) > 0
    for labels in ("state_labels", "input_labels", "output_labels"):
        assert getattr(lin, labels) == getattr(sys, labels) == getattr(pc, labels)


@pytest.mark.slow
def test_trajectory_points_are_mascots_simulated_states(paper):
    """operating_point(t) = mascot's RK4 run at t; the plant's u and the controller's inputs are the run's."""
    run = simulate_design(paper, variant=None, observer=True, network=True, t_final=0.5, step=1e-4,
                          output_step=1e-3).result
    k = 500
    assert abs(run.t[k] - 0.5) < 1e-12
    cl = operating_point(paper, 0.5)
    np.testing.assert_allclose(cl.x, run.w[k], rtol=1e-12, atol=1e-12 * np.max(np.abs(run.w[k])))
    np.testing.assert_allclose(cl.u, run.yd[k], rtol=1e-14)
    plant = operating_point(paper, 0.5, part="plant", agent=3)
    np.testing.assert_allclose(plant.x, run.w[k, 72:78], rtol=1e-12)  # agent 3's x: 2 · 36 states in
    np.testing.assert_allclose(plant.u, run.u[k, 2], rtol=1e-9, atol=1e-9 * np.max(np.abs(run.u[k])))
    ctrl = operating_point(paper, 0.5, part="controller", agent=1)  # neighbours 2, 3; pinned
    expected = np.concatenate([run.w[k, 0:6], run.y[k, 1], run.y[k, 2], run.yd[k]])
    np.testing.assert_allclose(ctrl.u, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ctrl.x, run.w[k, 6:36], rtol=1e-12, atol=1e-12 * np.max(np.abs(run.w[k])))
    start = operating_point(paper, 0.0)
    np.testing.assert_array_equal(start.x, initial_state(paper))


def test_affine_loop_at_its_equilibrium_reproduces_the_nonlinear_run():
    """scalar_n4 (tracking, no observer or network, F^4 = −x^4, G = 1, y^d = 1): x_i = (1, 0, 0, 0), ᾱ = 0.

    By hand from (16), (19), (36), (45), (54), (63): x_i^1 = 1 gives z_i^1 = 0, hence α^1 = 0 = ᾱ^1,
    z^2 = 0, α^2 = 0 = ᾱ^2, z^3 = 0, α^3 = 0 = ᾱ^3, z^4 = 0 and u = −(F^4 − ᾱ̇^3) = 0; ẋ^4 = −x^4 + u = 0.
    Every law is affine there, so the linear system from δx(0) = x(0) − x_e follows mascot's run.
    That equilibrium is unstable (the laws as printed have no ᾱ̇ feed-forward in (45), (54)):
    mascot's own run leaves its state limit at 0.62 s, so the comparison stops at 0.5 s.
    """
    design = load_design(ROOT / "tests" / "data" / "designs" / "scalar_n4.toml")
    per_agent = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # x^1..x^4, ᾱ^1..ᾱ^3
    xe, ue = np.tile(per_agent, 5), np.array([1.0])
    sys = to_control(design)
    assert sys.state_labels[:7] == ["agent1.x1[0]", "agent1.x2[0]", "agent1.x3[0]", "agent1.x4[0]",
                                    "agent1.alpha_bar1[0]", "agent1.alpha_bar2[0]", "agent1.alpha_bar3[0]"]
    np.testing.assert_array_equal(sys.dynamics(0.0, xe, ue), 0.0)  # the equilibrium
    lin = linearize(design, {"x": xe, "u": ue})
    A = central(lambda z: sys.dynamics(0.0, z, ue), xe, 35)
    assert _rel(lin.A, A) < 1e-9
    assert np.max(control.poles(lin).real) > 1.0  # unstable: see the docstring
    T = np.arange(501) * 1e-3
    resp = control.initial_response(lin, T, X0=initial_state(design) - xe)
    h_e = sys.output(0.0, xe, ue)  # y = 1, z1 = 0, u = 0
    run = simulate_design(design, variant=None, observer=True, network=True, t_final=0.5, step=1e-3,
                          output_step=1e-3, method="cvodes").result
    assert not run.diverged
    out = resp.outputs.T + h_e
    e_y, e_u = _rel(out[:, :5], run.y[:, :, 0]), _rel(out[:, 10:], run.u[:, :, 0])
    print(f"linearisation vs mascot cvodes over 0.5 s: y {e_y:.1e}, u {e_u:.1e}")
    assert e_y < 1e-6 and e_u < 1e-6, (e_y, e_u)


def test_poles_at_the_end_of_a_short_run_contain_the_weight_leakage(paper):
    """−λ/Γ = −2/10 (Table 1) with multiplicity at least N m (ι − 1) = 4 · 3 · 6 = 72 (module docstring)."""
    poles = linearized_poles(paper, 2.0, method="cvodes")
    assert poles.shape == (144,) and np.all(np.diff(-poles.real) >= 0)
    near = np.abs(poles + 0.2) < 1e-6
    assert near.sum() >= 72, near.sum()
    A = linearize(paper, 2.0, method="cvodes").A
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-8, atol=1e-8 * np.max(np.abs(poles)))
    # without the network, no pole at −0.2 is forced: the count is the network's
    assert (np.abs(linearized_poles(paper, 2.0, network=False, method="cvodes") + 0.2) < 1e-6).sum() < 72


def test_a_system_without_inputs(paper):
    lin = linearize(paper, 0.0, leader="design")
    assert lin.ninputs == 0 and lin.B.shape == (144, 0) and lin.D.shape == (36, 0)


@pytest.mark.parametrize("at", [-1.0, float("nan"), "final", True, {"x": np.zeros(3)}, {"x": np.zeros(144)},
                                {"x": np.zeros(144), "u": np.zeros(3), "y": 0}, {"x": np.zeros(144), "u": [np.inf] * 3},
                                OperatingPoint(0.0, np.zeros(144), np.zeros(2))])
def test_bad_points_are_usage_errors(paper, at):
    with pytest.raises(UsageError) as err:
        linearize(paper, at)
    assert err.value.option == "at" and "\n" not in str(err.value)


def test_too_large_for_a_dense_linearisation(paper, monkeypatch):
    monkeypatch.setattr(lin_module, "MAX_STATES", 100)
    with pytest.raises(UsageError) as err:
        linearize(paper, 0.0)
    assert err.value.option == "part"
    assert linearize(paper, 0.0, part="controller", agent=1).nstates == 30


def test_bad_step_and_method(paper):
    for kwargs, option in ((dict(step=-1.0), "step"), (dict(method="euler"), "method")):
        with pytest.raises(UsageError) as err:
            linearize(paper, 0.1, **kwargs)
        assert err.value.option == option
