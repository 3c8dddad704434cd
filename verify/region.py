r"""Region certificates: an invariant sublevel set of V that holds the initial states, and the ultimate bound.

The rigorous rate κ of :mod:`.theorem1` gives V̇ ≤ −κV + M with M of (77) built from
bounds s̄ on closed-loop signals (:mod:`mascot.symbolic.bounded_signals`). Those bounds
hold only where the trajectory is. On a sublevel set Ω_p = {(t, w): V(t, w) ≤ p} take
each bound as its supremum over the set, s̄(p) = sup_{Ω_p} |s|, computed soundly
(:mod:`.enclosure`: interval arithmetic over a box that contains Ω_p, and the mean value
form over the ellipsoid itself), and let M(p) be M with these bounds. Then:

1. **Invariance.** If M(p) ≤ κp, no trajectory starting in Ω_p leaves it: where V = p,
   V̇ ≤ −κp + M(p) ≤ 0. Along it V(t) ≤ V(0)e^{−κt} + (M(p)/κ)(1 − e^{−κt}) ≤ max(V(0), M(p)/κ) (78).
2. **The initial states.** V₀ = V(0, w(0)) of the design (enclosed at that point); a
   level p₀ ≥ V₀ with M(p₀) ≤ κp₀ is searched on a geometric grid upward from V₀.
3. **Shrinking.** From Ω_{p_k}, V ends below M(p_k)/κ; p_{k+1} = (1 + δ)M(p_k)/κ is
   invariant too, because M is nondecreasing in p (the sets, hence the suprema, grow
   with p): κp_{k+1} = (1 + δ)M(p_k) ≥ M(p_{k+1}). M is evaluated on a grid of levels and,
   between grid points, at the next grid point above (monotone, so never an
   underestimate), then at the level itself until a step shrinks it by less than 10⁻⁶.
   The last level p* bounds V ultimately: V(t) ≤ p* for all t after some T.
4. **What a user reads.** ½Eᵀ𝓛(L̃)E ≤ V ≤ p* gives |e_i| ≤ √(2p*[(L+H)⁻¹]_ii) for the tracking
   error e_i = y_i − y^d (``tracking``; as printed, V measures X¹, so |y_i − y^d| ≤
   √(2p*[(L+H)⁻¹]_ii) + Ȳ), and |z_i¹| = |((L+H)⊗I)E|_i ≤ √(2p*(L+H)_ii). These bound the
   Euclidean norm, hence every component: the final errors ``mascot simulate`` prints.

Time is enclosed over t ∈ [0, T_max] (:data:`T_MAX` = 10¹⁵ s): the certificate holds for
that long. A signal the enclosure cannot bound (a pole, a logarithm of a negative
number, a leader growing with t) has s̄ = ∞, and then no level is invariant.

References
----------
H. K. Khalil, *Nonlinear Systems*, 3rd ed. (2002), §4.8 (ultimate boundedness, invariant
sublevel sets); D. Wang, J. Huang, "Neural network-based adaptive dynamic surface control
for a class of uncertain nonlinear systems in strict-feedback form", IEEE TNN 16 (2005)
195–202 (the compact sets of DSC); Jin et al. (2023), eqs. (66)-(82).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from mascot.design.resolved import Design

from .enclosure import Box, EnclosureError, enclose, mean_value_bound, norm_bound
from .m_constant import design_contributions, evaluate_M
from mascot.symbolic.lyapunov_weights import augmented_laplacian, lyapunov_weights

__all__ = ["initial_level", "T_MAX", "SignalBound", "Level", "RegionCertificate", "RegionModel", "region_model",
           "region_certificate", "LEVELS", "leader_bound", "leader_amplitude", "error_bounds"]

#: The certificate's horizon, s: time is enclosed over [0, T_MAX].
T_MAX = 1e15
#: Levels of the grid per decade of p (M between them is taken at the next one above).
LEVELS = 8
#: Decades above V₀ searched for an invariant level.
UP_DECADES = 12
#: Decades below p₀ the shrinking may reach.
DOWN_DECADES = 30
#: Steps of the shrinking with M evaluated at the level itself, after the grid.
EXACT_STEPS = 40


@dataclass(frozen=True)
class SignalBound:
    """s̄(p) = sup over Ω_p of |s| for one signal at one level, and how it was obtained."""

    kind: str
    agent: int
    subsystem: int
    value: float
    how: str  # "interval", "mean value" or "constant"


@dataclass(frozen=True)
class Level:
    """One level p: M(p), the invariance test M(p) ≤ κp, and M's largest contribution there."""

    p: float
    M: float
    invariant: bool
    largest: str


@dataclass(frozen=True)
class RegionCertificate:
    """What :func:`region_certificate` established.

    Attributes
    ----------
    certified : bool
        An invariant Ω_{p₀} holds the design's initial states.
    reason : str
        Why not, in one sentence (empty when certified).
    kappa : float
        The rigorous rate used.
    V0 : float or None
        An upper bound of V at the initial states, t = 0.
    p0, p_final : float or None
        The invariant level holding the initial states, and the last level of the shrinking.
    levels : tuple of Level
        Every level evaluated (upward from V₀, then downward), for the report.
    bounds0, bounds_final : tuple of SignalBound
        s̄ at p₀ and at p_final.
    tracking_bound, consensus_bound : tuple of float
        Per agent (in order), the ultimate bounds of |y_i − y^d| and |z_i¹| (Euclidean).
    amplitude : float
        The leader's amplitude A (max over the design's horizon of |y^d| components), for %.
    seconds : float
    """

    certified: bool
    reason: str
    kappa: float
    V0: float | None = None
    p0: float | None = None
    p_final: float | None = None
    levels: tuple[Level, ...] = ()
    bounds0: tuple[SignalBound, ...] = ()
    bounds_final: tuple[SignalBound, ...] = ()
    tracking_bound: tuple[float, ...] = ()
    consensus_bound: tuple[float, ...] = ()
    amplitude: float = math.nan
    seconds: float = 0.0
    tracking: bool = True
    notes: tuple[str, ...] = field(default_factory=tuple)

    def to_json(self) -> dict:
        """The ``region`` object of ``mascot check --json`` (null for what does not exist)."""
        def num(x):
            return None if x is None or not math.isfinite(float(x)) else float(x)

        A = self.amplitude
        pct = (lambda v: num(100 * v / A)) if A and math.isfinite(A) and A > 0 else (lambda v: None)
        return {
            "certified": self.certified, "reason": self.reason, "kappa": num(self.kappa), "V0": num(self.V0),
            "p0": num(self.p0), "p_final": num(self.p_final), "horizon": T_MAX,
            "levels": [{"p": num(lv.p), "M": num(lv.M), "invariant": lv.invariant, "largest": lv.largest}
                       for lv in self.levels],
            "bounds0": [{"kind": b.kind, "agent": b.agent, "subsystem": b.subsystem, "value": num(b.value),
                         "how": b.how} for b in self.bounds0],
            "bounds_final": [{"kind": b.kind, "agent": b.agent, "subsystem": b.subsystem, "value": num(b.value),
                              "how": b.how} for b in self.bounds_final],
            "tracking_bound": [num(v) for v in self.tracking_bound],
            "tracking_bound_percent": [pct(v) for v in self.tracking_bound],
            "consensus_bound": [num(v) for v in self.consensus_bound],
            "consensus_bound_percent": [pct(v) for v in self.consensus_bound],
            "amplitude": num(A), "seconds": round(self.seconds, 3), "notes": list(self.notes),
        }


@dataclass(frozen=True, eq=False)
class _Compiled:
    """One signal as Functions of (t, ξ): its value, its Jacobian in the entries S it reads."""

    kind: str
    agent: int
    subsystem: int
    value: ca.Function | None
    jacobian: ca.Function | None
    S: np.ndarray
    rows: int
    constant: float | None = None


def _compile(signals, ec, ws) -> list[_Compiled]:
    out = []
    for s in signals:
        if isinstance(s.value, ca.DM):  # the weights W*: a constant
            v = np.asarray(s.value, dtype=float).ravel()
            out.append(_Compiled(s.kind, s.agent, s.subsystem, None, None, np.zeros(0, int), v.size,
                                 float(norm_bound(Box.point(v))[0])))
            continue
        expr = ca.substitute(s.value, ws, ec.w)
        deps = np.flatnonzero(np.asarray(ca.which_depends(expr, ec.xi, 1, False), dtype=bool))
        val = ca.Function(f"mascot_region_{s.kind}_{s.agent}_{s.subsystem}", [ec.t, ec.xi], [expr])
        jac = None
        if deps.size:
            sub = ca.vertcat(*[ec.xi[int(k)] for k in deps])
            jac = ca.Function(f"mascot_region_jac_{s.kind}_{s.agent}_{s.subsystem}", [ec.t, ec.xi],
                              [ca.densify(ca.reshape(ca.jacobian(expr, sub), -1, 1))])
        out.append(_Compiled(s.kind, s.agent, s.subsystem, val, jac, deps, int(expr.numel())))
    return out


def _sup_bounds(comp: list[_Compiled], radii: np.ndarray, Winv: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """s̄ at each level, (signals, levels): the smaller of the interval and the mean value bounds."""
    K = levels.size
    t_box = Box(np.zeros((1, K)), np.full((1, K), T_MAX))
    scale = np.sqrt(2 * levels)  # radius of ζ: ξ = R ζ, |ζ| ≤ √(2p)
    xi_box = Box(-np.outer(radii, scale), np.outer(radii, scale))
    out = np.full((len(comp), K), math.inf)
    chol: dict[bytes, np.ndarray] = {}
    for j, c in enumerate(comp):
        if c.constant is not None:
            out[j] = c.constant
            continue
        try:
            natural = norm_bound(enclose(c.value, [t_box, xi_box])[0])
            best = natural.copy()
            if c.jacobian is not None:
                zero = Box(np.zeros((radii.size, 1)), np.zeros((radii.size, 1)))
                at0 = enclose(c.value, [Box(np.zeros((1, 1)), np.full((1, 1), T_MAX)), zero])[0]
                key = c.S.tobytes()
                if key not in chol:
                    sub = Winv[np.ix_(c.S, c.S)]
                    chol[key] = np.linalg.cholesky((sub + sub.T) / 2)
                R = chol[key]
                jac = enclose(c.jacobian, [t_box, xi_box])[0]
                for k in range(K):
                    mv = mean_value_bound(at0, Box(jac.lo[:, k:k + 1], jac.hi[:, k:k + 1]), (c.rows, c.S.size), R,
                                          float(scale[k]))
                    best[k] = min(best[k], mv)
            else:
                best = norm_bound(enclose(c.value, [t_box, xi_box])[0])
            out[j] = best
        except EnclosureError:
            out[j] = math.inf
    return out


@dataclass(frozen=True, eq=False)
class RegionModel:
    """What a region certificate evaluates: the coordinates of V, the signals, M's terms.

    :meth:`suprema` gives s̄(p) for levels p; :meth:`M` the M of (77) with them.
    ``signals`` are (kind, agent, subsystem) in the order of the rows of :meth:`suprema`.
    """

    coordinates: object
    loop: object
    lyap: object
    compiled: tuple
    radii: np.ndarray
    Winv: np.ndarray
    contributions: tuple
    kappa: float

    @property
    def signals(self) -> list[tuple[str, int, int]]:
        return [(c.kind, c.agent, c.subsystem) for c in self.compiled]

    def suprema(self, levels) -> np.ndarray:
        """s̄ at each level, (signals, levels)."""
        return _sup_bounds(list(self.compiled), self.radii, self.Winv, np.atleast_1d(np.asarray(levels, float)))

    def M(self, bounds: np.ndarray, k: int = 0) -> tuple[float, str]:
        """M of (77) with the bounds of column ``k``, and the name of its largest term."""
        index = {(c.kind, c.agent, c.subsystem): j for j, c in enumerate(self.compiled)}

        def bound(agent, kind, q):
            j = index.get((kind, agent, q))
            return None if j is None else float(bounds[j, k])

        total = evaluate_M(self.contributions, bound)
        parts = [(evaluate_M([c], bound), c) for c in self.contributions]
        big = max(parts, key=lambda pc: pc[0]) if parts else (0.0, None)
        name = "" if big[1] is None else f"{big[1].kind} (agent {big[1].agent}, q = {big[1].subsystem})"
        return (math.inf if total is None else float(total)), name


def region_model(design: Design, report) -> RegionModel:
    """The :class:`RegionModel` of ``design`` (as run) for the rigorous rate of ``report``.

    Raises
    ------
    mascot.symbolic.error_coordinates.NotTriangular
        The laws cannot be written in the coordinates of V.
    """
    from mascot.symbolic.bounded_signals import bounded_signals
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.error_coordinates import error_coordinates
    from mascot.symbolic.lyapunov import lyapunov_terms

    from .proof_gaps import perturbations

    P = {(o.agent, o.subsystem): o.check.P for o in report.observers if o.check.P is not None}
    loop = build_closed_loop(design, None)
    lyap = lyapunov_terms(design, loop, P=P or None)
    ec = error_coordinates(design, loop, lyap)
    ws = ca.SX.sym("w", loop.size)
    per = perturbations(design)
    signals = bounded_signals(design, loop, lyap, ec.t, ws,
                              {i: [(p.kind, p.subsystem) for p in ps] for i, ps in per.items()})
    comp = _compile(signals, ec, ws)
    Winv = np.linalg.inv(ec.weight)
    Winv = (Winv + Winv.T) / 2
    radii = np.sqrt(np.maximum(np.diag(Winv), 0.0)) * (1 + 1e-12)  # |ξ_k| ≤ √(2p (𝐖⁻¹)_kk) on Ω_p
    active = {(i, q) for i, q in lyap.blocks}
    nets = {(f.agent, f.subsystem) for f in lyap.fits}
    contribs = tuple(c for c in design_contributions(design.agents, rigorous=True, perturbations=per,
                                                     digraph=report.digraph_rate)
                     if (c.kind != "disturbance" or (c.agent, c.subsystem) in active)
                     and (c.kind != "weight" or (c.agent, c.subsystem) in nets))
    return RegionModel(ec, loop, lyap, tuple(comp), radii, Winv, contribs, float(report.kappa_rigorous))


def region_certificate(design: Design, report, *, progress: Callable[[str], None] | None = None) -> RegionCertificate:
    """The region certificate of the module notes for the rigorous rate of ``report`` (``check_design(design)``).

    Parameters
    ----------
    design : Design
        As run (its variant and switches those of the laws certified).
    report : CheckReport
    progress : callable(str), optional

    Returns
    -------
    RegionCertificate
    """
    from mascot.symbolic.error_coordinates import NotTriangular

    start = time.perf_counter()
    say = progress or (lambda s: None)
    kap = report.kappa_rigorous
    tracking = {a.variant for a in design.agents} == {"tracking"}

    def refuse(reason: str, **kw) -> RegionCertificate:
        return RegionCertificate(False, reason, float(kap) if kap is not None else math.nan,
                                 seconds=time.perf_counter() - start, tracking=tracking, **kw)

    if kap is None or not kap > 0:
        return refuse("the rigorous rate is not positive: no sublevel set of V is invariant")
    if report.unbounded_terms:
        return refuse("a term of V̇ is left unbounded")
    if design.faults:
        return refuse("the design schedules [[faults]]: V of (68) describes the fault-free loop")
    if not all(g for a in design.agents for g in a.g_bounds_computed):
        return refuse("a G^q depends on the state: its bound λ̄ and its inverse on the region are not enclosed")
    say("region: the coordinates of V and the bounded signals")
    try:
        model = region_model(design, report)
    except NotTriangular as exc:
        return refuse(f"the laws cannot be written in the coordinates of V ({exc})")
    comp = list(model.compiled)
    say("region: V at the initial states")
    V0 = initial_level(model.lyap, model.loop)
    levels: list[Level] = []
    # 2. upward from V₀
    grid_up = V0 * 10.0 ** (np.arange(UP_DECADES * LEVELS + 1) / LEVELS) if V0 > 0 else np.array([1e-12])
    say(f"region: M(p) on {grid_up.size} levels above V₀ = {V0:.4g}")
    up = model.suprema(grid_up)
    p0 = None
    for k, p in enumerate(grid_up):
        M, name = model.M(up, k)
        levels.append(Level(float(p), M, bool(M <= kap * p), name))
        if M <= kap * p:
            p0, k0 = float(p), k
            break
    if p0 is None:
        worst = min(levels, key=lambda lv: lv.M / (kap * lv.p) if math.isfinite(lv.M) else math.inf)
        growth = _fastest(model, up)
        return refuse(f"no level p ≥ V₀ = {V0:.4g} has M(p) ≤ κp (κ = {kap:.4g}); the best ratio M(p)/(κp) = "
                      f"{worst.M / (kap * worst.p):.4g} at p = {worst.p:.4g}, where the largest term of M is "
                      f"{worst.largest}; {growth}", V0=V0, levels=tuple(levels))
    bounds0 = _bounds(comp, up[:, k0])
    # 3. shrinking, on a grid below p0 (M at a level between grid points: at the next one above)
    say("region: shrinking the level")
    grid_dn = p0 * 10.0 ** (-np.arange(1, DOWN_DECADES * LEVELS + 1) / LEVELS)
    dn = model.suprema(grid_dn)
    grid = np.concatenate([[p0], grid_dn])
    evaluated = [model.M(dn, k) for k in range(grid_dn.size)]
    Ms = [levels[-1].M] + [M for M, _ in evaluated]
    names = [levels[-1].largest] + [name for _, name in evaluated]
    p, j = p0, 0
    for _ in range(10 * DOWN_DECADES * LEVELS):
        nxt = (1 + 1e-9) * Ms[j] / kap  # V ends below M(p)/κ, and that level is invariant (monotone M)
        if not nxt < p * (1 - 1e-3):
            break
        above = np.flatnonzero(grid >= nxt)
        j = int(above[-1])  # the grid level just above nxt: M(nxt) ≤ M(grid[j])
        p = float(nxt)
        levels.append(Level(p, Ms[j], True, names[j]))
    final_column = up[:, k0] if j == 0 else dn[:, j - 1]
    for _ in range(EXACT_STEPS):  # the grid stalls within a grid step of the fixed point: M at p itself
        here = model.suprema([p])
        M, name = model.M(here, 0)
        nxt = (1 + 1e-9) * M / kap
        if not nxt < p * (1 - 1e-6):
            break
        p, final_column = float(nxt), here[:, 0]
        levels.append(Level(p, M, True, name))
    p_final = p
    bounds_final = _bounds(comp, final_column)
    track, cons = error_bounds(design, p_final, 0.0 if tracking else leader_bound(design))
    return RegionCertificate(True, "", float(kap), V0, p0, p_final, tuple(levels), bounds0, bounds_final, track,
                             cons, leader_amplitude(design), time.perf_counter() - start, tracking)


def error_bounds(design: Design, p: float,
                 Ybar: float = 0.0) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per agent, the bounds of |y_i − y^d| and |z_i¹| where V ≤ p (module notes, item 5).

    V ≥ ½Eᵀ(𝐑 ⊗ I)E (𝐑 = L̃, or L̃ᵀPL̃ for a digraph) and Z¹ = (L̃ ⊗ I)E, so |E_i|² ≤ 2p[𝐑⁻¹]_ii
    and |z_i¹|² ≤ 2p[L̃𝐑⁻¹L̃ᵀ]_ii (Cauchy–Schwarz in the 𝐑 inner product). ``Ybar`` ≥ sup|y^d| for
    the laws as printed, whose V measures X¹: |y_i − y^d| ≤ |X_i¹| + Ȳ and z_i¹ = (L̃X¹)_i − h_iy^d.
    """
    Lt = augmented_laplacian(design.graph.adjacency, design.graph.pinning)
    Rinv = np.linalg.inv(lyapunov_weights(design).consensus)
    h = np.asarray(design.graph.pinning, dtype=float)
    track = tuple(float(math.sqrt(2 * p * max(v, 0.0)) * (1 + 1e-12) + Ybar) for v in np.diag(Rinv))
    cons = tuple(float(math.sqrt(2 * p * max(v, 0.0)) * (1 + 1e-12) + h[i] * Ybar)
                 for i, v in enumerate(np.diag(Lt @ Rinv @ Lt.T)))
    return track, cons


def _bounds(comp: list[_Compiled], column: np.ndarray) -> tuple[SignalBound, ...]:
    return tuple(SignalBound(c.kind, c.agent, c.subsystem, float(v),
                             "constant" if c.constant is not None else "enclosure") for c, v in zip(comp, column))


def _fastest(model: RegionModel, up: np.ndarray) -> str:
    """Which term of M grows fastest with p over the levels tried (from the first to the last)."""
    if up.shape[1] < 2:
        return ""
    index = {(c.kind, c.agent, c.subsystem): j for j, c in enumerate(model.compiled)}
    growth = []
    for c in model.contributions:
        def at(k, c=c):
            def bound(agent, kind, q):
                j = index.get((kind, agent, q))
                return None if j is None else float(up[j, k])
            v = evaluate_M([c], bound)
            return math.inf if v is None else float(v)
        a, b = at(0), at(up.shape[1] - 1)
        growth.append(((b - a) if math.isfinite(b) else math.inf, c))
    top = max(growth, key=lambda g: g[0])
    return (f"the term growing fastest with p is {top[1].kind} (agent {top[1].agent}, q = {top[1].subsystem}): "
            f"{top[1].formula}")


def initial_level(lyap, loop) -> float:
    """V₀: an upper bound of V(0, w(0)) (the design's initial states), by interval arithmetic at that point."""
    V = lyap.terms.expand() if not lyap.terms.is_a("SXFunction") else lyap.terms
    out = enclose(V, [Box.point([0.0]), Box.point(loop.w0)])
    return float(out[5].hi[0, 0])


def leader_bound(design: Design) -> float:
    """An upper bound of sup_t |y^d(t)| over [0, T_MAX] (enclosure)."""
    from mascot.symbolic.closed_loop import leader_function

    f = leader_function(design)
    return float(norm_bound(enclose(f, [Box(np.zeros((1, 1)), np.full((1, 1), T_MAX))])[0])[0])


def leader_amplitude(design: Design) -> float:
    """A of :mod:`mascot.simulate.metrics`: max |y^d| component over the design's horizon, every 1 ms."""
    from mascot.symbolic.closed_loop import leader_function

    T = float(design.simulation.t_final)
    t = np.linspace(0.0, T, max(2, int(T / 1e-3) + 1))
    yd = np.asarray(leader_function(design).map(t.size)(t[None, :]), dtype=float)
    return float(np.abs(yd).max())
