"""Small hand-checkable designs for the synth tests: m = 1, n = 1 (observer and network on q = 1).

N agents on a path graph pinned at agent 1; G = 1, so λ̄¹ = 1. With C = 50 and N = 2,
λ(L + H) = (3 ± √5)/2, λ_max(Δ) = 2.618 and C1 holds for k ≤ 18.3.
"""

from __future__ import annotations

import numpy as np
import tomli_w

from mascot.design.loader import loads_design


def scalar_doc(*, gains=(2.0,), observer=True, network=True, gamma=1.0, lam=1.0, rules=1, k=5.0, C=50.0, N=2,
               analysis=None, agents=None) -> dict:
    A = np.diag(np.ones(N - 1), 1) + np.diag(np.ones(N - 1), -1)
    doc = {
        "name": "synth-scalar",
        "system": {"agents": N, "order": 1, "dim": 1, "model": "expressions", "F": {"1": ["0"]}, "G": {"1": [["1"]]}},
        "graph": {"adjacency": A.tolist(), "pinning": [1.0] + [0.0] * (N - 1)},
        "leader": {"output": ["sin(t)"]},
        "controller": {"k": k, "C": C},
        "agents": [{"initial_state": [0.0]} for _ in range(N)],
        "simulation": {"t_final": 10.0, "step": 1e-3},
    }
    if observer:
        doc["observer"] = {"order": len(gains), "subsystems": [1], "gains": [list(gains)]}
    if network:
        doc["network"] = {"subsystems": [1], "centers": np.linspace(-1, 1, rules).tolist() if rules > 1 else [0.0],
                          "width": 1.0, "learning_gain": gamma, "leakage": lam}
    if analysis:
        doc["analysis"] = analysis
    for i, extra in (agents or {}).items():
        doc["agents"][i - 1].update(extra)
    return doc


def scalar_design(**kw):
    return loads_design(tomli_w.dumps(scalar_doc(**kw)), source="<test>")


def crossing(phi: float, s: float, lam: float, a: float, pi: float) -> tuple[float, float]:
    """Hand formula: max over b of min(φ/(1/a + 1/b) − 1/2, λ(1 − 1/(2π)) − b s), and that b.

    Both terms equal at the best b: φab/(a + b) − 1/2 = L − sb, L = λ(1 − 1/(2π)), i.e.
    s b² + (φa − 1/2 − L + sa) b − a(L + 1/2) = 0 (the positive root).
    """
    L = lam * (1 - 1 / (2 * pi))
    B = phi * a - 0.5 - L + s * a
    b = (-B + np.sqrt(B * B + 4 * s * a * (L + 0.5))) / (2 * s)
    return L - s * b, b
