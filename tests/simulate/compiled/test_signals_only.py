"""Compiled runs without their states (issue 19: outputs at the cost they need).

``simulate_c(states=False)`` has the simulator write only u, y, y^d and z^1. The reference
is the full-state run of the same design (w, u written; y, y^d, z^1 evaluated from w by
the CasADi closed loop's ``outputs``): the signals must agree, and a run stopped at a bad
sample must end at the same sample with the same message, whose component and value
come from w in the reference and from the simulator's own report here.
"""

from __future__ import annotations

import numpy as np
import pytest

from mascot.simulate.compiled.build_cache import cached_build

from mascot.simulate.compiled.backend import simulate_c
from mascot.design.loader import load_design
from mascot.symbolic.closed_loop import build_closed_loop


pytestmark = pytest.mark.build




@pytest.fixture(scope="module")
def paper():
    return load_design(None)


@pytest.fixture(scope="module")
def setup(paper):
    loop = build_closed_loop(paper, "tracking")
    return loop, cached_build(paper, variant="tracking")


@pytest.mark.parametrize("method", ["rk4", "rodas5p"])
def test_a_run_without_states_has_the_signals_of_the_full_run(paper, setup, method) -> None:
    loop, project = setup
    kw = dict(variant="tracking", loop=loop, project=project, method=method, output_step=1e-3)
    full = simulate_c(paper, 0.3, 1e-4, **kw)
    light = simulate_c(paper, 0.3, 1e-4, states=False, **kw)
    assert light.w.shape == (full.t.size, 0) and np.array_equal(light.t, full.t)
    assert np.array_equal(light.y, full.y) and np.array_equal(light.yd, full.yd)  # copies of w, the same leader
    assert np.array_equal(light.u, full.u)  # the same controllers at the same samples
    scale = np.abs(full.z1).max()
    assert np.abs(light.z1 - full.z1).max() <= 1e-14 * scale  # (16) in C against CasADi's sparse product
    assert (light.steps, light.evaluations) == (full.steps, full.evaluations) and not light.diverged


def test_a_run_without_states_stops_where_the_full_run_does(paper, setup) -> None:
    loop, project = setup
    kw = dict(variant="tracking", loop=loop, project=project, state_limit=20000.0)  # max |w|: 1595 at t = 0, 58073 at 0.01 s
    full = simulate_c(paper, 0.5, 1e-4, **kw)
    light = simulate_c(paper, 0.5, 1e-4, states=False, **kw)
    assert full.diverged and 0 < full.t.size < 501  # a mid-run stop, not at t = 0
    assert light.diverged and light.t.size == full.t.size and light.diverged_at == full.diverged_at
    assert light.diverged_agent == full.diverged_agent and light.message == full.message
    assert "state_limit 20000" in light.message
    assert np.array_equal(light.y, full.y)
