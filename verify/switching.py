r"""Switching topologies: a region certificate that covers a design's schedule of graphs.

A design's topology faults (``link-loss``, ``link-weight``, ``leader-loss``, the graphs of a
``[switching]`` schedule, ``dropout`` with
``mode = "vanish"``) switch the graph at known times (:func:`mascot.design.faults.topology_phases`).
Each graph σ is a *mode* with its own V_σ (the paper's, or a digraph's weighted one) and its
own rigorous rate κ_σ (:func:`mascot.verify.check.check_design` of the design with that
graph). docs/check.md §5b derives the certificate:

1. **Within a mode** V̇_σ ≤ −κ_σV_σ + M_σ(p) on Ω_p^σ = {V_σ ≤ p} (§4, §5), so with κ = min κ_σ
   and M(p) = max M_σ(p) every mode obeys V̇ ≤ −κV + M(p).
2. **At a switch σ → σ'** the state w is continuous, but the coordinates are not: z¹ = (L̃_σ ⊗ I)E
   jumps, and with it ε¹ = ᾱ¹ − α¹ (and every ε^q whose α^q reads z¹). For constant G^q the
   laws are affine in z¹, so ξ_σ' = J ξ_σ with J constant: mascot composes the coordinate
   maps in CasADi, ξ_σ' = Ξ_σ'(t, Ψ_σ(t, ξ)), checks that its Jacobian is the same at random
   (t, ξ) and that ξ = 0 maps to 0, and takes μ_σσ' = λ_max(JᵀW_σ'J, W_σ) (generalised
   eigenvalue, scipy): V_σ'⁺ ≤ μ V_σ⁻, μ = max(1, max over the switches of μ_σσ').
3. **Average dwell time** (Hespanha & Morse 1999): when the number of switches N(t, s) in (s, t]
   is at most N₀ + (t − s)/τ_a, integrating 1. across the jumps of 2. gives
   V(t) ≤ μ^{N₀}[e^{−λ(t−s)}V(s) + M/λ], λ = κ − ln μ/τ_a > 0: the schedule needs τ_a > τ* = ln μ/κ.
   For the design's (finite) schedule and a τ_a, N₀ = max over switches i ≤ j of
   (j − i + 1) − (t_j − t_i)/τ_a, rounded up.
4. **The region.** A level p with μ^{N₀}(V₀ + M(p)/λ) ≤ p holds every trajectory from the initial
   states in ∪_σ Ω_p^σ (the first time V would reach p contradicts the bound, where the
   suprema still hold). mascot tries τ_a = τ*(1 + 2^k), k = −3..6, and τ_a = ∞ (N₀ = all
   switches), on the grid of levels of §5, and keeps the smallest p. After the last switch
   the final mode alone has V ≤ M_last(p)/κ_last ultimately.

The bounds a user reads: while switching |y_i − y^d| ≤ max_σ √(2p[𝐑_σ⁻¹]_ii), ultimately
√(2p*[𝐑_last⁻¹]_ii) with p* = M_last(p)/κ_last (𝐑_σ of :mod:`mascot.symbolic.lyapunov_weights`).

References
----------
J. P. Hespanha, A. S. Morse, "Stability of switched systems with average dwell-time", Proc. 38th
IEEE CDC (1999) 2655-2660, Theorem 1.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mascot.design.faults import topology_phases
from mascot.design.resolved import Design

__all__ = ["SWITCHABLE", "Mode", "SwitchingCertificate", "switching_certificate", "is_switching", "dwell_N0",
           "jump_factor", "schedule_modes", "mode_coordinates", "LevelSuprema", "level_suprema", "first_rate_gap"]

#: The fault kinds that only switch the graph (the others change the loop itself).
SWITCHABLE = ("link-loss", "link-weight", "leader-loss", "topology")
#: τ_a = τ*(1 + 2^k) for these k (and τ_a = ∞).
TAU_STEPS = tuple(range(-3, 7))


def is_switching(design: Design) -> bool:
    """The design's faults only switch its graph (``dropout`` counts with ``mode = "vanish"``)."""
    return bool(design.faults) and all(f.kind in SWITCHABLE or (f.kind == "dropout" and f.mode == "vanish")
                                       for f in design.faults)


@dataclass(frozen=True, eq=False)
class Mode:
    """One graph of the schedule: its intervals, its design (graph replaced, no faults) and its check."""

    index: int
    intervals: tuple[tuple[float, float], ...]
    design: Design
    report: Any

    @property
    def kappa(self) -> float | None:
        return self.report.kappa_rigorous


@dataclass(frozen=True, eq=False)
class SwitchingCertificate:
    """What :func:`switching_certificate` established (module notes)."""

    certified: bool
    reason: str
    modes: tuple[Mode, ...] = ()
    schedule: tuple[tuple[float, float, int], ...] = ()
    """(start, end, mode) per interval, in time order."""
    jumps: tuple[tuple[int, int, float], ...] = ()
    """(from mode, to mode, μ) for every pair the schedule switches between."""
    mu: float = math.nan
    kappa: float = math.nan
    required_dwell: float = math.nan
    """τ* = ln μ / κ: the average dwell time the schedule must exceed."""
    min_dwell: float = math.nan
    """The shortest interval between two switches of the schedule."""
    tau_a: float = math.nan
    N0: int | None = None
    p: float | None = None
    p_final: float | None = None
    V0: float | None = None
    tracking_bound: tuple[float, ...] = ()
    """While switching: max over the modes of √(2p[𝐑_σ⁻¹]_ii), per agent."""
    tracking_bound_final: tuple[float, ...] = ()
    """After the last switch: √(2p*[𝐑_last⁻¹]_ii)."""
    consensus_bound_final: tuple[float, ...] = ()
    """After the last switch: the bound of |z_i¹| in the last graph (:func:`.region.error_bounds`)."""
    seconds: float = 0.0
    tried: tuple[tuple[float, int, float | None], ...] = field(default_factory=tuple)
    """(τ_a, N₀, the smallest level p that works or None) for every τ_a tried."""
    levels: Any = field(default=None, repr=False)
    """The :class:`LevelSuprema` computed (None when refused before them): reused by :mod:`.dwell`."""

    def to_json(self) -> dict:
        num = (lambda x: None if x is None or not math.isfinite(float(x)) else float(x))
        return {
            "certified": self.certified, "reason": self.reason or None,
            "modes": [{"mode": m.index, "intervals": [[a, None if not math.isfinite(b) else b] for a, b in m.intervals],
                       "kappa_rigorous": num(m.kappa), "verdict_alone": m.report.verdict} for m in self.modes],
            "jumps": [{"from": a, "to": b, "mu": num(mu)} for a, b, mu in self.jumps],
            "mu": num(self.mu), "kappa": num(self.kappa), "required_dwell": num(self.required_dwell),
            "min_dwell": num(self.min_dwell), "tau_a": num(self.tau_a), "N0": self.N0, "p": num(self.p),
            "p_final": num(self.p_final), "V0": num(self.V0),
            "tracking_bound": [num(v) for v in self.tracking_bound],
            "tracking_bound_final": [num(v) for v in self.tracking_bound_final],
            "tried": [{"tau_a": num(t), "N0": n, "p": num(p)} for t, n, p in self.tried],
        }


def dwell_N0(switches: list[float], tau_a: float) -> int:
    """The smallest integer N₀ with N(t, s) ≤ N₀ + (t − s)/τ_a for the switch times given (module notes, 3)."""
    if not switches:
        return 0
    if not math.isfinite(tau_a):
        return len(switches)
    s = np.asarray(sorted(switches), dtype=float)
    worst = 0.0
    for i in range(s.size):
        worst = max(worst, float(np.max(np.arange(1, s.size - i + 1) - (s[i:] - s[i]) / tau_a)))
    return int(math.ceil(worst - 1e-12))


def schedule_modes(design: Design, check) -> tuple[list[Mode], list[tuple[float, float, int]]]:
    """The distinct graphs of ``design``'s schedule, each checked alone, and the (start, end, mode) intervals."""
    horizon = max([design.simulation.t_final, *(f.start for f in design.faults)])
    phases = topology_phases(design.graph.adjacency, design.graph.pinning, design.faults, horizon)
    modes: list[Mode] = []
    keys: dict[bytes, int] = {}
    schedule = []
    for ph in phases:
        if ph.end <= ph.start:
            continue
        key = np.concatenate([ph.adjacency.ravel(), ph.pinning]).tobytes()
        if key not in keys:
            graph = replace(design.graph, adjacency=ph.adjacency.copy(), pinning=ph.pinning.copy())
            d = replace(design, graph=graph, faults=())
            keys[key] = len(modes)
            modes.append(Mode(len(modes) + 1, (), d, check(d, region=False)))
        k = keys[key]
        end = math.inf if ph.end >= horizon and any(f.end == math.inf for f in design.faults) else ph.end
        schedule.append((ph.start, end, k + 1))
        m = modes[k]
        modes[k] = replace(m, intervals=m.intervals + ((ph.start, end),))
    return modes, schedule


def mode_coordinates(mode: Mode):
    """(loop, lyap, error coordinates) of a mode: what :func:`jump_factor` composes."""
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.error_coordinates import error_coordinates
    from mascot.symbolic.lyapunov import lyapunov_terms

    P = {(o.agent, o.subsystem): o.check.P for o in mode.report.observers if o.check.P is not None}
    loop = build_closed_loop(mode.design, None)
    lyap = lyapunov_terms(mode.design, loop, P=P or None)
    return loop, lyap, error_coordinates(mode.design, loop, lyap)


def jump_factor(a, b, *, samples: int = 8, seed: int = 0) -> float:
    """μ with V_b ≤ μ V_a at a switch a → b (module notes, 2); ``a``, ``b`` are (loop, lyap, ec) of two modes.

    The map ξ_a ↦ ξ_b is linear by the laws' form (constant G: every α^q affine in z¹); it is
    confirmed numerically, not assumed: 0 maps to 0, and at ``samples`` − 1 random (t, ξ), with
    |ξ| over six decades, the Jacobian is the one at 0 and ξ_b = Jξ_a.

    Raises ValueError when ξ_b is not a linear function of ξ_a (a law not affine in z¹).
    """
    import casadi as ca
    import scipy.linalg

    _, _, ec_a = a
    _, lyap_b, ec_b = b
    psi = ec_a.function()
    t, xi = ca.MX.sym("t"), ca.MX.sym("xi", ec_a.size)
    to_b = lyap_b.coordinates(t, psi(t, xi))
    f = ca.Function("mascot_switch_jump", [t, xi], [to_b, ca.jacobian(to_b, xi)])
    rng = np.random.default_rng(seed)
    J0 = None
    scale = 1.0
    for k in range(samples):
        tk = float(rng.uniform(0.0, 20.0)) if k else 0.0
        x = rng.standard_normal(ec_a.size) * (0.0 if k == 0 else 10.0 ** (-3 + 6 * (k - 1) / max(samples - 2, 1)))
        val, J = (np.asarray(v, dtype=float) for v in f(tk, x))
        val = val.ravel()
        if k == 0:
            J0 = J
            scale = max(1.0, float(np.max(np.abs(J))))
            if np.max(np.abs(val)) > 1e-9 * scale:
                raise ValueError("ξ = 0 does not map to 0 at a switch")
        elif np.max(np.abs(J - J0)) > 1e-9 * scale or np.max(np.abs(val - J0 @ x)) > 1e-8 * scale * (1 + np.max(np.abs(x))):
            raise ValueError("the coordinates after a switch are not a linear function of those before "
                             "(a law not affine in z¹, or a state-dependent G)")
    Wa, Wb = ec_a.weight, ec_b.weight
    Wa = (Wa + Wa.T) / 2
    A = J0.T @ ((Wb + Wb.T) / 2) @ J0
    return float(scipy.linalg.eigh((A + A.T) / 2, Wa, eigvals_only=True)[-1])


def first_rate_gap(modes: list[Mode]) -> str:
    """Why the modes admit no certificate (a graph without a sound rate, a state-dependent G), or ""."""
    for m in modes:
        if not m.report.rate_sound:
            when = ", ".join(f"t = {a:g}…{b:g} s" for a, b in m.intervals)
            return (f"the graph of mode {m.index} ({when}) has no sound rate"
                    + (f": {m.report.reasons[0]}" if m.report.reasons else ""))
        if not all(g for a in m.design.agents for g in a.g_bounds_computed):
            return "a G^q depends on the state: the jump map and the region are not enclosed"
    return ""


@dataclass(frozen=True, eq=False)
class LevelSuprema:
    """The levels p tried (from V₀ of the first mode up) and M(p) = max over the modes of M_σ(p) on each."""

    models: dict
    V0: float
    grid: np.ndarray
    M: np.ndarray


def level_suprema(modes: list[Mode], first: Mode) -> LevelSuprema:
    """M(p) over the grid of levels of docs/check.md §5, the largest over ``modes``; V₀ in ``first``'s V."""
    from .region import LEVELS, UP_DECADES, initial_level, region_model

    models = {m.index: region_model(m.design, m.report) for m in modes}
    V0 = initial_level(models[first.index].lyap, models[first.index].loop)
    grid = max(V0, 1e-12) * 10.0 ** (np.arange(UP_DECADES * LEVELS + 1) / LEVELS)
    Ms = np.full(grid.size, -math.inf)
    for model in models.values():
        sup = model.suprema(grid)
        Ms = np.maximum(Ms, [model.M(sup, k)[0] for k in range(grid.size)])
    return LevelSuprema(models, float(V0), grid, Ms)


def switching_certificate(design: Design, *, check, progress: Callable[[str], None] | None = None
                          ) -> SwitchingCertificate:
    """The certificate of the module notes for ``design``'s topology schedule; ``check`` is ``check_design``."""
    from .region import error_bounds, leader_bound

    start = time.perf_counter()
    say = progress or (lambda s: None)
    say("switching: the rate of every graph of the schedule")
    modes, schedule = schedule_modes(design, check)

    def refuse(reason: str, **kw) -> SwitchingCertificate:
        return SwitchingCertificate(False, reason, tuple(modes), tuple(schedule), seconds=time.perf_counter() - start,
                                    **kw)

    gap = first_rate_gap(modes)
    if gap:
        return refuse(gap)
    kappa = min(m.kappa for m in modes)
    say(f"switching: the jump factors between {len(modes)} graphs")
    coords = {m.index: mode_coordinates(m) for m in modes}
    pairs = sorted({(schedule[k][2], schedule[k + 1][2]) for k in range(len(schedule) - 1)})
    jumps = []
    try:
        for a, b in pairs:
            jumps.append((a, b, jump_factor(coords[a], coords[b])))
    except ValueError as exc:
        return refuse(f"no jump factor: {exc}")
    mu = max([1.0, *(j[2] for j in jumps)])
    switches = [schedule[k + 1][0] for k in range(len(schedule) - 1)]
    required = math.log(mu) / kappa
    gaps = np.diff(switches) if len(switches) > 1 else np.array([])
    min_dwell = float(np.min(gaps)) if gaps.size else (math.inf if not switches else
                                                        float(switches[0]))
    base = dict(jumps=tuple(jumps), mu=mu, kappa=kappa, required_dwell=required, min_dwell=min_dwell)
    say("switching: the suprema of every graph's signals over the levels")
    lv = level_suprema(modes, modes[schedule[0][2] - 1])
    models, V0, grid, Ms = lv.models, lv.V0, lv.grid, lv.M
    base["levels"] = lv
    taus = [math.inf] + [required * (1 + 2.0 ** k) for k in TAU_STEPS] if required > 0 else [math.inf]
    if required < min_dwell < math.inf:  # τ_a = the shortest dwell: N₀ = 1 (every gap is at least τ_a), so this
        taus.append(min_dwell)            # schedule is never worse off than in the dwell-time class of §5c
    tried, best = [], None
    for tau in taus:
        lam = kappa - (math.log(mu) / tau if math.isfinite(tau) else 0.0)
        if not lam > 0:
            continue
        N0 = dwell_N0(switches, tau)
        factor = mu ** N0
        ok = np.flatnonzero(factor * (V0 + Ms / lam) <= grid)
        p = float(grid[ok[0]]) if ok.size else None
        tried.append((tau, N0, p))
        if p is not None and (best is None or p < best[2]):
            best = (tau, N0, p)
    if best is None:
        k = int(np.argmin([(mu ** n) * (V0 + Ms[0] / (kappa - (math.log(mu) / t if math.isfinite(t) else 0)))
                           / grid[0] for t, n, _ in tried])) if tried else 0
        return refuse(f"no level p ≥ V₀ = {V0:.4g} has μ^N₀(V₀ + M(p)/λ) ≤ p: the jump factor μ = {mu:.4g} "
                      f"over N₀ = {tried[k][1] if tried else '—'} switches outweighs the decay (κ = {kappa:.4g}; the "
                      f"schedule's shortest dwell {min_dwell:.4g} s against the average dwell time ln μ/κ = "
                      f"{required:.4g} s it must exceed)", V0=V0, tried=tuple(tried), **base)
    tau, N0, p = best
    last = modes[schedule[-1][2] - 1]
    model = models[last.index]
    M_last = model.M(model.suprema([p]), 0)[0]
    p_final = min(p, (1 + 1e-9) * M_last / last.kappa)
    Ybar = 0.0 if {a.variant for a in design.agents} == {"tracking"} else leader_bound(design)  # §5, item 5
    bounds = [error_bounds(m.design, p, Ybar)[0] for m in modes]
    final, final_z = error_bounds(last.design, p_final, Ybar)
    return SwitchingCertificate(True, "", tuple(modes), tuple(schedule), tau_a=tau, N0=N0, p=p, p_final=p_final,
                                V0=V0, tracking_bound=tuple(float(v) for v in np.max(bounds, axis=0)),
                                tracking_bound_final=final, consensus_bound_final=final_z, seconds=time.perf_counter() - start, tried=tuple(tried),
                                **base)
