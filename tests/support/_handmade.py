"""Small hand-made closed loops with the :class:`ClosedLoop` interface, for tests.

``tracking_loop``: N double integrators x_i = [p_i; v_i] (p_i, v_i in R^m) with the
PD tracking law u_i = ÿ^d - k_p (p_i - y^d) - k_d (v_i - ẏ^d), leader
y^d = [sin t, cos t, ...]. The tracking error e_i = p_i - y^d obeys
ë + k_d ė + k_p e = 0, so e_i(t) is known in closed form (matrix exponential of
[[0, 1], [-k_p, -k_d]]). z_i^1 = sum_j a_ij (y_i - y_j) + h_i (y_i - y^d) on a path
graph pinned at agent 1, as in (16).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from mascot.symbolic.closed_loop import AgentLayout, ClosedLoop


def leader(t, m: int):
    """y^d, ẏ^d, ÿ^d: component j is sin(t + j π/2)."""
    ph = [j * np.pi / 2 for j in range(m)]
    yd = ca.vertcat(*[ca.sin(t + p) for p in ph])
    yd1 = ca.vertcat(*[ca.cos(t + p) for p in ph])
    return yd, yd1, -yd


def tracking_loop(N: int = 2, m: int = 2, kp: float = 4.0, kd: float = 4.0, x0=None, scale: float = 1.0,
                  extra: int = 0) -> ClosedLoop:
    """The PD loop above; ``extra`` appends per-agent integrator states ∫ p dt (an 'eta')."""
    t = ca.SX.sym("t")
    per = 2 * m + extra
    w = ca.SX.sym("w", N * per)
    yd, yd1, yd2 = leader(t, m)
    dws, ys, us, layout = [], [], [], []
    for i in range(N):
        p, v = w[i * per:i * per + m], w[i * per + m:i * per + 2 * m]
        u = yd2 - kp * (p - yd) - kd * (v - yd1)
        dw = [v, scale * u]
        eta = {}
        if extra:
            dw.append(ca.vertcat(*[p[j % m] for j in range(extra)]))
            eta = {2: slice(i * per + 2 * m, (i + 1) * per)}
        dws += dw
        ys.append(p)
        us.append(u)
        layout.append(AgentLayout(x=slice(i * per, i * per + 2 * m), eta=eta))
    A = np.diag(np.ones(N - 1), 1) + np.diag(np.ones(N - 1), -1)
    h = np.zeros(N)
    h[0] = 1.0
    z1 = [sum(A[i, j] * (ys[i] - ys[j]) for j in range(N)) + h[i] * (ys[i] - yd) for i in range(N)]
    rhs = ca.Function("hand_rhs", [t, w], [ca.vertcat(*dws)])
    signals = ca.Function("hand_signals", [t, w], [ca.vertcat(*ys), yd, ca.vertcat(*z1), ca.vertcat(*us)])
    if x0 is None:
        x0 = np.concatenate([np.r_[np.full(m, 0.5 * (i + 1)), np.zeros(m), np.zeros(extra)] for i in range(N)])
    return ClosedLoop(rhs=rhs, signals=signals, w0=np.asarray(x0, float), size=N * per, layout=tuple(layout),
                      variant="hand-made", observer=True, network=True)


def blowup_loop() -> ClosedLoop:
    """ẇ = w², w(0) = 1: w(t) = 1/(1 - t) leaves every bound as t -> 1."""
    t, w = ca.SX.sym("t"), ca.SX.sym("w")
    rhs = ca.Function("blowup_rhs", [t, w], [w ** 2])
    signals = ca.Function("blowup_signals", [t, w], [w, ca.sin(t), w - ca.sin(t), -w])
    return ClosedLoop(rhs=rhs, signals=signals, w0=np.array([1.0]), size=1, layout=(AgentLayout(x=slice(0, 1)),),
                      variant="hand-made", observer=True, network=True)
