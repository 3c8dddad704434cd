"""Operating points and random inputs of a controller, for validation and accuracy figures.

The operating point of controller c is its first agent's measurements at t = 0 (x_i(0),
the neighbours' y_j(0), y^d(0)) with ξ_i(0) from the closed loop's w0. Random inputs
spread every component uniformly around it: centre ± max(1, |centre|) (seeded, so the
figures are reproducible).
"""

from __future__ import annotations

import numpy as np

from .project_spec import ControllerSpec, CodegenSpec

__all__ = ["operating_point", "random_inputs"]


def operating_point(spec: CodegenSpec, cs: ControllerSpec) -> list[np.ndarray]:
    """[x, xn, (yd), xi] of controller ``cs`` at t = 0 (columns)."""
    i = cs.agents[0] - 1
    w0 = np.asarray(spec.loop.w0, dtype=float)
    nm, m = spec.n * spec.m, spec.m
    x = w0[spec.x_off[i]:spec.x_off[i] + nm]
    xn = np.concatenate([w0[spec.x_off[spec.col[e]]:spec.x_off[spec.col[e]] + m]
                         for e in range(spec.row_ptr[i], spec.row_ptr[i + 1])] or [np.zeros(0)])
    yd = np.asarray(spec.leader(0.0), dtype=float).ravel()
    xi = w0[spec.xi_off[i]:spec.xi_off[i] + cs.nxi]
    return [x, xn] + ([yd] if cs.controller.pinned else []) + [xi]


def random_inputs(spec: CodegenSpec, cs: ControllerSpec, K: int, seed: int = 0) -> list[np.ndarray]:
    """``K`` random inputs of controller ``cs``: one array (size, K) per input, around its operating point."""
    rng = np.random.default_rng(seed + 7919 * cs.index)
    out = []
    for centre in operating_point(spec, cs):
        c = centre.reshape(-1, 1)
        out.append(c + np.maximum(1.0, np.abs(c)) * rng.uniform(-1.0, 1.0, size=(c.shape[0], K)))
    return out
