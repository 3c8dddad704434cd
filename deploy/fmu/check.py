"""The FMUs checked by FMPy, the client they are for (run by ``mascot codegen --fmu --build``).

Two figures, both from FMPy (PyPI ``fmpy``, the ``[fmu]`` extra):

1. ``fmpy.validate_fmu`` on every archive: the model description against the FMI 2.0
   XML schema, variable names, causality/variability/initial combinations, start
   values, units and the model structure. Passed when no archive has a problem.
2. ``fmpy.simulate_fmu`` on the closed-loop FMU (its default method rk4 at the design's
   step, output every :func:`~mascot.simulate.output_grid.output_step_for` seconds) against
   the compiled simulator run by :func:`mascot.simulate.compiled.backend.simulate_c` (what ``mascot simulate
   --backend c`` runs) on the same step and grid: y, u and z^1 compared with
   :func:`mascot.deploy.validation.deviation` (per component, relative to its largest magnitude).
   Tolerance :data:`FMU_TOL`, the simulation tolerance of :mod:`mascot.deploy.validation`.

The controller FMUs are validated by (1); driving them in a loop with a plant is the
test suite's job (``tests/deploy/test_fmu.py``: against the same sampled-data loop computed with
the CasADi Functions).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mascot.deploy.validation import SIMULATION_TOL, deviation

if TYPE_CHECKING:
    from mascot.simulate.compiled.project import Generated

__all__ = ["FMU_TOL", "check_fmus", "closed_loop_names", "stack_signals"]

FMU_TOL = SIMULATION_TOL


def closed_loop_names(N: int, m: int, s: int) -> list[str]:
    """The closed-loop FMU's output names y, u, z1 in the order of :func:`stack_signals`."""
    return ([f"y[{i},{l}]" for i in range(1, N + 1) for l in range(1, m + 1)]
            + [f"u[{i},{l}]" for i in range(1, N + 1) for l in range(1, s + 1)]
            + [f"z1[{i},{l}]" for i in range(1, N + 1) for l in range(1, m + 1)])


def stack_signals(result) -> np.ndarray:
    """[y | u | z1] of a :class:`~mascot.simulate.trajectory.SimulationResult`, one row per sample."""
    K = len(result.t)
    return np.concatenate([result.y.reshape(K, -1), result.u.reshape(K, -1), result.z1.reshape(K, -1)], axis=1)


def check_fmus(design, fmu: dict, project: Path, horizon: float | None, gen: Generated) -> dict:
    """Validate every built FMU of ``fmu`` and compare the closed-loop FMU with the compiled simulator.

    Parameters
    ----------
    design : Design
    fmu : dict
        :func:`.writer.build_fmus`'s result.
    project : Path
        The built project (its ``mascot_sim``, the reference).
    horizon : float or None
        Seconds compared (None: the design's horizon; at most the design's).
    gen : Generated

    Returns
    -------
    dict
        ``{"problems": {file: [...]}, "valid", "closed_loop": {"horizon", "compared_until", "step",
        "output_step", "samples", "same_grid", "max_rel_deviation", "tolerance", "passed", "wall_fmpy",
        "wall_c", "diverged", "error"}, "passed"}``. A loop that diverges is compared on the samples
        before it; an exception of FMPy is reported in ``error`` (and fails the check), never raised.

    Raises
    ------
    UsageError
        FMPy does not import (``--fmu``).
    """
    from mascot.kernel.errors import UsageError
    from mascot.simulate.output_grid import output_step_for
    from mascot.simulate.compiled.backend import simulate_c
    from .writer import INSTALL_HINT

    try:
        import fmpy
        from fmpy.validation import validate_fmu
    except ImportError as exc:
        raise UsageError(f"FMPy is installed but does not import ({exc}): {INSTALL_HINT}", option="--fmu") from None

    problems = {e["file"]: list(validate_fmu(e["path"])) for e in fmu["fmus"]}
    h = float(design.simulation.step)
    T = design.simulation.t_final if horizon is None else min(float(horizon), design.simulation.t_final)
    dt = output_step_for(T, h)
    spec = gen.spec
    ref = simulate_c(design, T, h, output_step=dt, project=Path(project), loop=spec.loop)
    until = float(ref.t[-1]) if ref.diverged else T  # a diverging loop: the samples before it (the FMU: fmi2Error)
    closed = next(e for e in fmu["fmus"] if e["kind"] == "closed_loop")
    names = closed_loop_names(spec.N, spec.m, spec.s)
    start = time.perf_counter()
    error, dev, K, same_grid = "", float("inf"), 0, False
    try:
        res = fmpy.simulate_fmu(closed["path"], stop_time=until, output_interval=dt, output=names)
    except Exception as exc:  # FMPy raises on fmi2Error: report it, never crash the command
        error = f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - start
    if not error:
        got = np.stack([res[n] for n in names], axis=1)
        want = stack_signals(ref)
        K = min(len(got), len(want))
        same_grid = bool(K > 0 and np.allclose(res["time"][:K], ref.t[:K], rtol=0, atol=1e-9 * max(1.0, until)))
        dev = deviation(got[:K], want[:K]) if same_grid else float("inf")
    cl = {"horizon": T, "compared_until": until, "step": h, "output_step": dt, "samples": int(K),
          "same_grid": same_grid, "max_rel_deviation": dev, "tolerance": FMU_TOL, "passed": bool(dev <= FMU_TOL),
          "wall_fmpy": wall, "wall_c": ref.wall_time, "diverged": bool(ref.diverged), "error": error}
    valid = not any(problems.values())
    return {"problems": problems, "valid": valid, "closed_loop": cl, "passed": bool(valid and cl["passed"])}
