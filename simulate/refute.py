r"""Refuting a decay rate: a closed-loop state where V̇ + κV − M > 0, M taken at that state.

Theorem 1 ends in V̇ ≤ −κV + M (77). A claimed rate κ is refuted by one state (t, w)
of the closed loop where

.. math:: g(t, w) = \dot V(t, w) + \kappa V(t, w) - M(t, w) > 0,

with V of (68) and V̇ along the design's own plant (:mod:`mascot.symbolic.lyapunov`,
exact derivatives by CasADi) and M(t, w) the *smallest M for which the theorem's
hypotheses hold at that state*: M of (77) with its unknown bounds replaced by the
values they bound there,

.. math:: M(t, w) = \sum_i\Big[\sum_{q<n}\tfrac12|B_i^q|^2 + \sum_{obs\ q} a_i^q|D_i^{q(r)}|^2
          + \sum_{net\ q}\tfrac{\lambda_i^q\pi_i^q}{2}\,c\,|W_i^{q*}|^2\Big],

B_i^q = −α̇_i^q the derivative of the virtual control the DSC filter (19) sees (66)-(67)
(α = ᾱ + Υᾱ̇, since ε = ᾱ − α = −Υᾱ̇), D^{q(r)} the r-th total derivative of the
compounded disturbance, W* the least-squares weights of (6), c = λ_max(Γ⁻¹) for the
rigorous rate and 1 for the printed κ (:func:`mascot.verify.m_constant.ultimate_bounds`).
Any bound a design could give is at least these values, so a state with g > 0 breaks
(77) for every admissible choice of B̄, β, ‖W*‖.

:func:`refute` searches the region R = {t ∈ [0, t_final], every state in [−R, R]}:
random samples of g (numpy-seeded), structured starts on the design's own trajectory
(states the closed loop visits, where the theorem must hold), and multistart IPOPT from
the best of them on the NLP max g (gradients exact; the Hessian by L-BFGS, since the
exact one needs third derivatives of the closed loop). A refuting state is confirmed
by integrating the closed loop from it over a short horizon and comparing V with
(78), V(τ) ≤ V₀e^{−κτ} + (M/κ)(1 − e^{−κτ}), on every [0, τ] with M the largest M(t, w)
on [0, τ] (the bound holds wherever (77) does).

"Not refuted" is never a proof: it means no counterexample was found in region R with
that many starts.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (6), (19),
(65)-(68), (77), (78).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .ipopt_search import Interrupts, finite, ipopt_starts

__all__ = ["RateRefutation", "Refutation", "refute", "gap_function", "confirm_run"]

#: g above this (relative to 1 + |V̇| + κV + M at the state) counts as a counterexample.
REL_TOL = 1e-9


@dataclass(frozen=True)
class RateRefutation:
    """The search for one rate.

    Attributes
    ----------
    rate : str
        ``"printed"`` or ``"rigorous"``.
    kappa : float or None
        The rate searched (None: undefined for the design).
    refuted : bool
        A state with g > 0 was found.
    g, t, V, Vdot, M : float
        At the best state found (largest g).
    state : ndarray
        The closed-loop state w there.
    errors : dict of str to float
        The error coordinates there: |X¹|, |z| (q ≥ 2), |ε|, |W̃|, D̃ᵀPD̃.
    trajectory_confirms : bool or None
        Whether V leaves the bound (78) when the closed loop is integrated from the state
        (None: not refuted, so not integrated).
    note : str
    """

    rate: str
    kappa: float | None
    refuted: bool
    g: float
    t: float
    state: np.ndarray
    errors: dict[str, float]
    V: float
    Vdot: float
    M: float
    trajectory_confirms: bool | None
    note: str = ""
    curve: tuple | None = None
    """(τ, V(τ), the bound (78)) of the confirming run from the state, for a figure (not in the JSON)."""

    @property
    def status(self) -> str:
        """``"refuted"``, ``"not refuted"`` (searched, nothing found: never a proof) or ``"nothing to attack"``
        (the rate is undefined or not positive: (77) claims no decay)."""
        if self.refuted:
            return "refuted"
        return "nothing to attack" if self.kappa is None or not self.kappa > 0 else "not refuted"

    def to_json(self) -> dict:
        """The documented JSON object of ``mascot refute --json`` for this rate (strict JSON: null, never NaN)."""
        return {"status": self.status, "refuted": self.refuted, "g": finite(self.g), "t": finite(self.t),
                "state": [finite(v) for v in self.state], "errors": {k: finite(v) for k, v in self.errors.items()},
                "V": finite(self.V), "Vdot": finite(self.Vdot), "M": finite(self.M), "kappa": finite(self.kappa),
                "trajectory_confirms": self.trajectory_confirms, "note": self.note}


@dataclass(frozen=True)
class Refutation:
    """The search for every rate asked."""

    design: str
    region: float
    starts: int
    samples: int
    seed: int
    rates: dict[str, RateRefutation] = field(default_factory=dict)
    trajectory_note: str = ""
    """One line about the design's own run that gave the trajectory starts (its divergence, when it diverged)."""

    @property
    def refuted(self) -> bool:
        """Some rate was refuted."""
        return any(r.refuted for r in self.rates.values())

    @property
    def status(self) -> str:
        """``"refuted"`` (some rate), ``"nothing to attack"`` (no rate asked is positive) or ``"not refuted"``."""
        if self.refuted:
            return "refuted"
        if self.rates and all(r.status == "nothing to attack" for r in self.rates.values()):
            return "nothing to attack"
        return "not refuted"

    def to_json(self) -> dict:
        return {"design": self.design, "box": finite(self.region), "starts": self.starts, "samples": self.samples,
                "seed": self.seed, "status": self.status, "refuted": self.refuted,
                "trajectory_note": self.trajectory_note,
                "rates": {k: v.to_json() for k, v in self.rates.items()}}


def gap_function(design, loop, lyap, kappa: float, *, rigorous: bool, digraph=None) -> ca.Function:
    """``g(t, w) -> (g, V, Vdot, M)`` of the module docstring, as one CasADi Function (MX).

    M is theorem1's one definition (:func:`mascot.verify.m_constant.m_contributions`) with
    each bound replaced by its signal's value at (t, w) (:mod:`.bounded_signals`), in the
    smooth form :func:`~mascot.verify.m_constant.evaluate_M_squared`. ``design`` is the
    design as run (its variant and switches those of ``loop``); ``digraph`` the
    :class:`~mascot.verify.digraph.DigraphRate` of a directed design's weighted V (``CheckReport.digraph_rate``).
    """
    from mascot.verify.proof_gaps import perturbations
    from mascot.verify.m_constant import design_contributions, evaluate_M_squared

    from .bounded_signals import bounded_signals

    t, w = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    V = lyap.terms(t, w)[5]
    Vd = lyap.Vdot(t, w)
    norm2 = {(s.agent, s.kind, s.subsystem): s.norm2 for s in bounded_signals(design, loop, lyap, t, w)}
    active_obs = {(i, q) for i, q in lyap.blocks}
    active_net = {(f.agent, f.subsystem) for f in lyap.fits}
    per = perturbations(design) if rigorous else {}
    parts = [c for c in design_contributions(design.agents, rigorous=rigorous, perturbations=per,
                                             digraph=digraph if rigorous else None)
             if (c.kind != "disturbance" or (c.agent, c.subsystem) in active_obs)
             and (c.kind != "weight" or (c.agent, c.subsystem) in active_net)]
    M = evaluate_M_squared(parts, lambda i, kind, q: norm2[(i, kind, q)])
    g = Vd + kappa * V - M
    return ca.Function("mascot_refute_gap", [t, w], [g, V, Vd, M], ["t", "w"], ["g", "V", "Vdot", "M"])


#: Block starts: the design's state at the end of its own run, one block of coordinates moved by
#: these fractions of R in a random direction (the slow directions of V are whole blocks: W̃, D̃, z, ε, X).
BLOCK_SCALES = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
#: Agents whose blocks are moved one at a time (beyond them, only all agents' blocks together).
BLOCK_AGENTS = 8


def _block_starts(design, loop, traj, region: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """Starts derived from the terms of V: one block far from the trajectory's end.

    A block is one agent's x¹, its x^{q≥2}, one η^q, one Ŵ^q or its ᾱ (at most
    :data:`BLOCK_AGENTS` agents, and the same block of every agent at once); it is moved by
    each of :data:`BLOCK_SCALES` × R along ±u, u a random unit vector (two directions:
    the slow direction of V̇ need not be where the random one points).
    """
    m = design.system.dim
    every: dict[str, list[int]] = {}
    blocks: list[list[int]] = []
    for i, lay in enumerate(loop.layout):
        xs = list(range(lay.x.start, lay.x.stop))
        own = {"X1": xs[:m], "x_higher": xs[m:]}
        for name, table in (("eta", lay.eta), ("W", lay.W), ("alpha_bar", lay.alpha_bar)):
            for q, sl in table.items():
                own[f"{name}{q}"] = list(range(sl.start, sl.stop))
        for name, idx in own.items():
            every.setdefault(name, []).extend(idx)
            if i < BLOCK_AGENTS and idx:
                blocks.append(idx)
    blocks += [idx for idx in every.values() if idx]
    base, t_end = traj.w[-1], float(traj.t[-1])
    ts, ws = [], []
    for idx in blocks:
        u = rng.standard_normal(len(idx))
        u /= np.linalg.norm(u)
        for sign in (1.0, -1.0):
            for s in BLOCK_SCALES:
                w = base.copy()
                w[idx] += sign * s * region * u
                ts.append(t_end)
                ws.append(np.clip(w, -region, region))
    return np.asarray(ts), np.asarray(ws).reshape(len(ts), loop.size)


def _ray_starts(design, loop, lyap, P: dict, traj, region: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """Starts along the slow directions the rate's own terms name (docs/check.md, Refute).

    * the **leakage ray** of each network (agent, q): W̃ = s (v ⊗ u), v the eigenvector of
      the smallest eigenvalue of Γ⁻¹ (the slowest leakage), u ⊥ Φ̄(Z) at the state, so
      W̃ ⊙_m Φ = 0: the controller and the observer do not see W̃, and ½|W̃|² decays only at
      2λ vᵀΓ⁻¹v (about 2λ/λ_max(Γ)), not at the rate the printed κ claims;
    * the **observer ray** of each observer (agent, q): D̃ moved along the eigenvector of
      the smallest generalised eigenvalue of (S, P), S = Q − I/2 − cPᵀP (the rigorous
      observer rate's direction), by changing η (D̂ = η + k x^q).

    Each from the end of the design's own run, at the scales :data:`BLOCK_SCALES` × R, both
    signs, at most :data:`BLOCK_AGENTS` agents.
    """
    from mascot.symbolic.hodo import observer_matrix
    import scipy.linalg

    base, t_end, m = traj.w[-1], float(traj.t[-1]), design.system.dim
    fits = {(f.agent, f.subsystem): f.W for f in lyap.fits}
    directions: list[tuple[slice, np.ndarray, np.ndarray]] = []  # (slice of w, the value at s = 0, unit direction)
    for agent, lay in list(zip(design.agents, loop.layout))[:BLOCK_AGENTS]:
        for q, sl in lay.W.items():
            net = agent.network
            Z = base[lay.x][(q - 1) * m:q * m]
            phi = np.exp(-np.sum((Z[None, :] - np.asarray(net.centers, dtype=float).ravel()[:, None]) ** 2, axis=1)
                         / net.width ** 2)  # (4), rbf.rbf_basis
            u = rng.standard_normal(phi.size)
            u -= phi * (u @ phi) / max(phi @ phi, 1e-300)
            if np.linalg.norm(u) == 0:
                continue
            lam, vec = np.linalg.eigh(np.linalg.inv(np.atleast_2d(net.learning_gain[q])))
            d = np.kron(vec[:, 0], u / np.linalg.norm(u))
            star = fits.get((agent.index, q), np.zeros(d.size))
            directions.append((sl, star, -d))  # Ŵ = W* − s d, i.e. W̃ = s d
        for q, sl in lay.eta.items():
            Pq = P.get((agent.index, q))
            if Pq is None:
                continue
            K = observer_matrix(agent.observer.gains[q])
            c = 1 / agent.analysis.a[q] + (1 / agent.analysis.b[q] if agent.network and q in agent.network.subsystems
                                            else 0.0)
            S = agent.analysis.Q[q] - np.eye(K.shape[0]) / 2 - c * Pq.T @ Pq  # (76)
            _, vecs = scipy.linalg.eigh((S + S.T) / 2, Pq)
            directions.append((sl, base[sl], -vecs[:, 0] / np.linalg.norm(vecs[:, 0])))  # D̃ += s v: η −= s v
    ts, ws = [], []
    for sl, zero, d in directions:
        for sign in (1.0, -1.0):
            for scale in BLOCK_SCALES:
                w = base.copy()
                w[sl] = zero + sign * scale * region * d
                ts.append(t_end)
                ws.append(np.clip(w, -region, region))
    return np.asarray(ts, dtype=float), np.asarray(ws, dtype=float).reshape(len(ts), loop.size)


def _errors(design, loop, lyap, t: float, w: np.ndarray) -> dict[str, float]:
    comps = [float(v) for v in lyap.terms(t, w)]
    m = design.system.dim
    X = np.concatenate([w[lay.x][:m] for lay in loop.layout])
    return {"X1": float(np.linalg.norm(X)), "z": float(np.sqrt(2 * max(comps[1], 0.0))),
            "epsilon": float(np.sqrt(2 * max(comps[2], 0.0))), "W_tilde": float(np.sqrt(2 * max(comps[3], 0.0))),
            "D_tilde_P": comps[4]}


def confirm_run(design, loop, gap: ca.Function, kappa: float, t0: float, w0: np.ndarray):
    """Integrate from (t0, w0); the first horizon on which V leaves the bound (78), if any.

    g > 0 at the start means V rises above (78) for a while; how long depends on how fast
    M(t, w) grows along the run, so horizons of 1e-2/κ down to 1e-6/κ are tried, 100
    RK4 steps each, every step a sample, until one shows it. On each [0, τ_k] the bound
    uses M = the largest M(t, w) there, since (77) on [0, τ_k] then implies (78).

    Returns
    -------
    (bool, ndarray or None, ndarray or None, ndarray or None)
        Whether it confirms, and τ, V(τ) and the bound of the horizon shown (the last
        tried when none confirms; None when the run blew up at once).
    """
    from .fault_run import shifted_loop
    from .simulation import simulate

    limit = 1e3 * max(1.0, float(np.max(np.abs(w0))))  # the state starts large: count only a blow-up beyond it
    shifted = shifted_loop(loop, t0, w0)
    shown = (None, None, None)
    for horizon in (1e-2 / kappa, 1e-3 / kappa, 1e-4 / kappa, 1e-5 / kappa, 1e-6 / kappa):
        step = horizon / 100
        res = simulate(shifted, horizon, step, output_step=step, state_limit=limit)
        if res.t.size < 2:
            return True, None, None, None  # it blew up within the first step: V left every bound
        _, V, _, M = (np.asarray(v, dtype=float).ravel() for v in gap.map(res.t.size)(res.t[None, :] + t0, res.w.T))
        if not np.all(np.isfinite(V)):
            return True, None, None, None
        tau = res.t - res.t[0]
        bound = V[0] * np.exp(-kappa * tau) + np.fmax.accumulate(M) / kappa * (-np.expm1(-kappa * tau))  # (78)
        shown = (tau, V, bound)
        if np.any(V[1:] > bound[1:] + 1e-12 * (1 + np.abs(bound[1:]))):
            return (True, *shown)
    return (False, *shown)


def refute(design, *, rates: tuple[str, ...] = ("printed", "rigorous"), region: float = 1e6, starts: int = 9,
           samples: int = 512, seed: int = 0, max_iter: int = 150,
           progress: Callable[[str], None] | None = None) -> Refutation:
    """Search for states that break V̇ ≤ −κV + M (77) for each rate; see the module docstring.

    Parameters
    ----------
    design : Design
    rates : tuple of {"printed", "rigorous"}
    region : float
        R: every closed-loop state in [−R, R] (t in [0, t_final]); the default 1e6 is the
        state size at which the simulators call a run diverged.
    starts : int
        IPOPT runs per rate, from the best sampled and trajectory states.
    samples : int
        Random states sampled per rate (numpy default_rng(seed)).
    seed : int
    max_iter : int
        IPOPT iterations per start.
    progress : callable(str), optional
        Told what is being done.

    Returns
    -------
    Refutation
    """
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.lyapunov import lyapunov_terms
    from mascot.verify.check import check_design

    from .simulation import simulate

    say = progress or (lambda s: None)
    report = check_design(design)
    P = {(o.agent, o.subsystem): o.check.P for o in report.observers if o.check.P is not None}
    say("building V, V̇ and M(t, w)")
    loop = build_closed_loop(design, None, observer=True, network=True)
    lyap = lyapunov_terms(design, loop, P=P or None)
    T = float(design.simulation.t_final)
    rng = np.random.default_rng(seed)
    say("the design's own trajectory (structured starts)")
    horizon = min(T, 2.0)
    traj = simulate(loop, horizon, design.simulation.step, output_step=max(design.simulation.step, horizon / 200))
    note = (f"the design's own run diverges at t = {traj.diverged_at:.6g} s"
            + (f" (agent {traj.diverged_agent})" if traj.diverged_agent else "")
            + f": only its {traj.t.size} states before that are trajectory starts" if traj.diverged else
            f"the design's own run over its first {horizon:g} s gives {traj.t.size} trajectory starts")
    say(note)
    out = Refutation(design.name, float(region), int(starts), int(samples), int(seed), trajectory_note=note)
    for rate in rates:
        kappa = report.kappa if rate == "printed" else report.kappa_rigorous
        if kappa is None or not kappa > 0:
            out.rates[rate] = RateRefutation(rate, kappa, False, float("nan"), 0.0, np.asarray(loop.w0), {},
                                             float("nan"), float("nan"), float("nan"), None,
                                             "κ is not positive: (77) claims no decay, nothing to refute")
            continue
        say(f"{rate} κ = {kappa:.6g}: sampling")
        gap = gap_function(design, loop, lyap, float(kappa), rigorous=rate == "rigorous", digraph=report.digraph_rate)
        ts = rng.uniform(0.0, T, samples)
        ws = rng.uniform(-region, region, (samples, loop.size))
        bt, bw = _block_starts(design, loop, traj, region, rng)
        rt, rw = _ray_starts(design, loop, lyap, P, traj, region, rng)
        bt, bw = np.concatenate([rt, bt]), np.concatenate([rw, bw])  # the structured starts: rays first
        cand_t = np.concatenate([ts, traj.t, bt])
        cand_w = np.concatenate([ws, np.clip(traj.w, -region, region), bw])
        with np.errstate(all="ignore"):
            gs = np.asarray(gap.map(cand_t.size)(cand_t[None, :], cand_w.T)[0], dtype=float).ravel()
        gs = np.where(np.isfinite(gs), gs, -np.inf)
        order = np.argsort(-gs)
        picks: list[int] = []
        for lo, hi in ((0, samples), (samples + traj.t.size, gs.size), (samples, samples + traj.t.size)):
            share = max(1, starts // 3)  # the best of each kind: samples, block starts, trajectory states
            picks += [int(lo + k) for k in np.argsort(-gs[lo:hi])[:share] if lo + k not in picks]
        picks += [int(k) for k in order if int(k) not in picks][: max(0, starts - len(picks))]
        best = (gs[order[0]], float(cand_t[order[0]]), cand_w[order[0]].copy())
        x = ca.MX.sym("x", 1 + loop.size)
        nlp = {"x": x, "f": -gap(x[0], x[1:])[0]}
        solver = ca.nlpsol("mascot_refute", "ipopt", nlp, {
            "ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": int(max_iter), "ipopt.sb": "yes",
            "ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-8})
        lbx = np.r_[0.0, -region * np.ones(loop.size)]
        ubx = np.r_[T, region * np.ones(loop.size)]
        with Interrupts() as interrupts:
            found = ipopt_starts(solver, gap, picks[:starts], cand_t, cand_w, lbx, ubx, interrupts,
                                  lambda n: say(f"{rate} κ = {kappa:.6g}: IPOPT start {n}/{min(starts, len(picks))}"))
        for gv, tx, wx in found:
            if gv > best[0]:
                best = (gv, tx, wx)
        gv, tb, wb = best
        g, V, Vd, M = (float(v) for v in gap(tb, wb))
        refuted = bool(np.isfinite(g) and g > REL_TOL * (1 + abs(Vd) + abs(kappa * V) + abs(M)))
        confirms, curve = None, None
        if refuted:
            say(f"{rate} κ = {kappa:.6g}: confirming by integration")
            confirms, *arrays = confirm_run(design, loop, gap, float(kappa), tb, wb)
            curve = None if arrays[0] is None else tuple(arrays)
        note = (f"V̇ + κV − M = {g:.6g} > 0 at t = {tb:.6g} s" if refuted else
                f"no counterexample found in the box R = {region:g} with {samples} samples, "
                f"{traj.t.size} trajectory states and {min(starts, len(picks))} IPOPT starts")
        out.rates[rate] = RateRefutation(rate, float(kappa), refuted, g, tb, wb, _errors(design, loop, lyap, tb, wb),
                                         V, Vd, M, confirms, note, curve)
    return out
