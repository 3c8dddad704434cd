r"""`mascot synth --gains`: gains for which Theorem 1 (printed κ of (77)) reaches a target.

Each term of κ involves few gains, so the search decomposes:

* k_i (used by no law, only by κ and C1) is raised to the target if below it; C_i^1 then
  meets C1; C_i^q (q = 2..n) meet the virtual/final terms, Υ_i^q the filter term, each by
  the smallest change in the spectral norm (C + δI, Υ's eigenvalues clipped).
* An observer + network block (same q) reaches level ℓ with a = a_max, π = π_max iff
  (λe − ℓ)(φ*(K)/(1/2 + ℓ) − 1/a_max) ≥ s, e = 1 − 1/(2π_max) (:mod:`.blocks`). The
  gains there are the leakage λ, a scale σ ≥ 1 of Γ (s ∝ 1/σ²) and the observer poles:
  k^{qℓ} = c_ℓ I with s^r + c₁s^{r−1} + ... + c_r = Π(s + p_j), p_j > 0 real, so K stays
  Hurwitz. Given the poles, the best λ and σ have closed forms (a 1-D scan over λ).

The size of a change is the Euclidean norm of the natural-log ratios new/old of the scalar
gains changed (λ, σ, each c_ℓ; ‖k^{qℓ}‖₂ stands for a non-scalar old gain). Fewer changed
gain groups win first, then the smaller norm. Caps (:class:`GainCaps`) bound every gain.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from mascot.design.resolved import Design
from mascot.design.writer import Edit
from mascot.kernel.errors import UsageError

from .blocks import Block, BlockSolver
from .edits import GainChange, build_edits
from .poles import coefficients, observer_block
from .design_blocks import blocks_of, graph_spectrum
from .constants import A_MAX, PI_MAX
from .certificate import Certificate
from .gain_certificate import fixed_caps_certificate, gain_caps_certificate

__all__ = ["GainCaps", "GainChange", "GainsResult", "synth_gains", "coefficients"]

#: Width of the last bracket of the bisection for the smallest feasible leakage, in log λ relative to the
#: bracket's start (λ* to about 1e-12 relative; the answer is the bracket's feasible end).
BISECTION_TOL = 1e-12


@dataclass(frozen=True)
class GainCaps:
    """Caps on the gains; None: derived from ``[simulation]`` (see :meth:`resolve`)."""

    C_max: float = 1e4  #: λ_max(C_i^q) ≤ C_max
    upsilon_min: float | None = None  #: λ_min(Υ_i^q) ≥ this; default 10 × simulation.step
    pole_min: float | None = None  #: observer poles ≥ this; default 5 / simulation.t_final
    pole_max: float | None = None  #: observer poles ≤ this; default 0.1 / simulation.step
    gamma_max: float = 1e4  #: λ_max(Γ_i^q) ≤ gamma_max (Γ is only scaled up)
    leakage_max: float = 1e3  #: λ_i^q ≤ leakage_max (λ is only raised)

    def resolve(self, design: Design) -> "GainCaps":
        sim = design.simulation
        return replace(self, upsilon_min=self.upsilon_min or 10 * sim.step,
                       pole_min=self.pole_min or 5 / sim.t_final, pole_max=self.pole_max or 0.1 / sim.step)


@dataclass(frozen=True)
class GainsResult:
    target: float
    reachable: bool
    changes: tuple[GainChange, ...]
    edits: tuple[Edit, ...]
    reason: str | None
    certificate: Certificate | None = None  #: why the caps are not enough (:mod:`.gain_certificate`)


def _g(x: float) -> str:
    return f"{x:.6g}"


class _BlockSearch:
    """The cheapest gains of one observer/network block reaching ``level`` (printed κ)."""

    def __init__(self, blk: Block, gains, Gamma: np.ndarray, rules: int, caps: GainCaps, bs: BlockSolver):
        self.blk, self.caps, self.bs, self.rules = blk, caps, bs, rules
        self.e = 1 - 1 / (2 * bs.pi_max)
        self.g_low = float(np.linalg.eigvalsh(Gamma)[0])
        self.sigma_cap = caps.gamma_max / float(np.linalg.eigvalsh(Gamma)[-1])
        self.c0 = np.array([float(np.linalg.norm(np.atleast_2d(k), 2)) for k in gains]) if gains else None
        self._phi: dict[tuple, float] = {}

    def phi(self, poles) -> float:
        key = tuple(np.round(poles, 12)) if poles is not None else None
        if key not in self._phi:
            K = self.blk.K if poles is None else observer_block(coefficients(poles))
            self._phi[key] = self.bs.capacity(K, 0.0).phi
        return self._phi[key]

    def coupling(self, poles) -> float:
        """s of (76) for these poles (None: the design's): Σ_ℓ ι λ_max(Γ⁻¹kᵀkΓ⁻¹) with k = c I."""
        if poles is None:
            return self.blk.s
        return self.rules * float(np.sum(coefficients(poles) ** 2)) / self.g_low ** 2  # (76) for k = c I

    def _pole_cost2(self, poles) -> float:
        return 0.0 if poles is None else float(np.sum(np.log(coefficients(poles) / self.c0) ** 2))

    def _scaled(self, poles, lam: float | None, sig: float) -> Block:
        """The block with these poles, leakage λ and Γ scaled by σ (Γ⁻¹'s eigenvalues and s shrink)."""
        blk = self.blk
        K = blk.K if poles is None or blk.K is None else observer_block(coefficients(poles))
        g_min = None if blk.g_min is None else blk.g_min / sig
        g_max = None if blk.g_max is None else blk.g_max / sig
        return replace(blk, K=K, lam=lam if blk.lam is not None else None, g_min=g_min, g_max=g_max,
                       s=self.coupling(poles) / sig ** 2 if blk.kind == "both" else blk.s)

    def _continuous_rigorous(self, poles, level: float, free_lam: bool, free_sigma: bool):
        """As :meth:`continuous` for the rigorous rate: exact block feasibility, scan over σ, bisection in λ.

        The rigorous network term 2[λ(λ_min(Γ⁻¹) − λ_max(Γ⁻¹)/(2π)) − b s] weakens as Γ grows
        (Γ⁻¹ ∝ 1/σ) while the coupling s falls as 1/σ², so σ is scanned (41 points of
        log σ); for each σ the feasible λ form an interval [λ*, cap] (the terms grow with
        λ), λ* found by bisection.
        """
        lam0, blk = self.blk.lam, self.blk
        feasible = self.bs.feasible
        if blk.kind == "observer":
            return (self._pole_cost2(poles), None, 1.0) if feasible(self._scaled(poles, None, 1.0), level) else None
        x_cap = math.log(self.caps.leakage_max / lam0) if free_lam and self.caps.leakage_max > lam0 else 0.0
        ys = np.linspace(0.0, math.log(self.sigma_cap), 41) if free_sigma and self.sigma_cap > 1 else [0.0]
        best = None
        for y in ys:
            if best is not None and y * y >= best[0]:
                break  # cost = x² + y² ≥ y², and y only grows: nothing further can be cheaper
            sig = math.exp(y)

            def ok(x: float) -> bool:
                return feasible(self._scaled(poles, lam0 * math.exp(x), sig), level)

            if not ok(x_cap):
                continue
            lo, hi = 0.0, x_cap
            if not ok(0.0):
                while hi - lo > BISECTION_TOL * max(1.0, x_cap):  # λ* to a relative 1e-12, feasible side
                    mid = (lo + hi) / 2
                    lo, hi = (lo, mid) if ok(mid) else (mid, hi)
                x = hi
            else:
                x = 0.0
            cost = x * x + y * y
            if best is None or cost < best[0]:
                best = (cost, lam0 * math.exp(x), sig)
        if best is None:
            return None
        return self._pole_cost2(poles) + best[0], best[1], best[2]

    def continuous(self, poles, level: float, free_lam: bool, free_sigma: bool):
        """(cost², λ, σ) reaching ``level`` with these poles, or None."""
        if self.bs.rigorous:
            return self._continuous_rigorous(poles, level, free_lam, free_sigma)
        lam0, blk = self.blk.lam, self.blk
        D = self.phi(poles) / (0.5 + level) - 1 / self.bs.a_max if blk.K is not None else None
        if blk.kind == "observer":
            return (self._pole_cost2(poles), None, 1.0) if D is not None and D >= 0 else None
        if blk.kind == "network":
            need = level / self.e
            return (0.0, lam0, 1.0) if need <= lam0 else (
                (math.log(need / lam0) ** 2, need, 1.0) if free_lam and need <= self.caps.leakage_max else None)
        if not D > 0:
            return None
        s0, lam_cap = self.coupling(poles), self.caps.leakage_max if free_lam else lam0
        x_cap = math.log(lam_cap / lam0) if lam_cap > lam0 else 0.0
        xs = np.unique(np.r_[0.0, np.linspace(0, x_cap, 400) if free_lam else []])
        net = lam0 * np.exp(xs) * self.e - level
        with np.errstate(divide="ignore", invalid="ignore"):
            y = np.where(net > 0, 0.5 * np.log(s0 / (net * D)), np.inf)
        y = np.maximum(y, 0.0)
        ok = (y <= (math.log(self.sigma_cap) if free_sigma else 0.0) + 1e-15) & np.isfinite(y)
        if not ok.any():
            return None
        cost = np.where(ok, xs ** 2 + y ** 2, np.inf)
        j = int(np.argmin(cost))
        return self._pole_cost2(poles) + float(cost[j]), lam0 * math.exp(xs[j]), math.exp(y[j])

    def grid(self) -> list:
        r, lo, hi = len(self.c0), self.caps.pole_min, self.caps.pole_max
        ps = np.geomspace(lo, hi, {1: 80, 2: 36, 3: 16}.get(r, 8))
        return [np.array(p) for p in itertools.combinations_with_replacement(ps, r)]

    def best(self, level: float):
        """(groups changed, cost, poles or None, λ, σ) of the cheapest feasible subset."""
        kinds = {"observer": ("poles",), "network": ("leakage",), "both": ("leakage", "learning_gain", "poles")}
        groups = kinds[self.blk.kind]
        for size in range(0, len(groups) + 1):
            found = []
            subs = sorted(itertools.combinations(groups, size), key=lambda sub: "poles" in sub)
            for sub in subs:
                if "poles" not in sub:
                    out = self.continuous(None, level, "leakage" in sub, "learning_gain" in sub)
                    if out is not None:
                        found.append((out[0], sub, None, out[1], out[2]))
                    continue
                if not self.bs.rigorous and self.blk.kind == "both" and "leakage" not in sub \
                        and self.blk.lam * self.e <= level:
                    continue  # the network term stays below the level whatever the poles
                for cost_p, p in sorted(((self._pole_cost2(p), p) for p in self.grid()), key=lambda c: c[0]):
                    if found and cost_p >= min(f[0] for f in found):
                        break  # cheapest poles first: none further can beat what is found (no SDP needed)
                    out = self.continuous(p, level, "leakage" in sub, "learning_gain" in sub)
                    if out is not None:
                        found.append((out[0], sub, p, out[1], out[2]))
            if found:
                cost, sub, p, lam, sig = min(found, key=lambda f: f[0])
                return self._rounded(level, sub, math.sqrt(cost), p, lam, sig)
        return None

    def _rounded(self, level, sub, cost, p, lam, sig):
        """λ and σ rounded up to 3 significant digits (both only help), poles to 3 if still feasible."""
        up = lambda x: float(f"{x:.3g}") if float(f"{x:.3g}") >= x else float(f"{x * (1 + 5e-3):.3g}")  # noqa: E731
        lam2 = up(lam) if "leakage" in sub else lam
        sig2 = up(sig) if "learning_gain" in sub else sig
        p2 = None if p is None else np.array([float(f"{x:.3g}") for x in p])
        for cand in ((p2, lam2, sig2), (p, lam2, sig2), (p, lam, sig)):
            if self._reaches(cand[0], level, cand[1], cand[2]) and (cand[1] is None or cand[1] <= self.caps.leakage_max) \
                    and cand[2] <= self.sigma_cap:
                return sub, cost, cand[0], cand[1], cand[2]
        return sub, cost, p, lam, sig

    def level_at_caps(self, poles) -> float:
        """The largest level with these poles (None: the design's), λ at its cap and the best end of σ."""
        blk, caps, bs = self.blk, self.caps, self.bs
        lam = caps.leakage_max if blk.lam is not None else None
        if bs.rigorous:  # a larger Γ weakens the rigorous leakage: try both ends of σ
            return max(bs.max_level(self._scaled(poles, lam, sig)) for sig in (1.0, self.sigma_cap))
        K = blk.K if poles is None else observer_block(coefficients(poles))
        s = self.coupling(poles) / self.sigma_cap ** 2 if blk.kind == "both" else 0.0
        return bs.max_level(replace(blk, K=K, lam=lam, s=s))

    def _reaches(self, poles, level, lam, sig) -> bool:
        blk = self.blk
        if self.bs.rigorous:
            return self.bs.feasible(self._scaled(poles, lam, sig), level)
        if blk.kind == "network":
            return lam * self.e >= level
        D = self.phi(poles) / (0.5 + level) - 1 / self.bs.a_max
        if blk.kind == "observer":
            return D >= 0
        return D > 0 and (lam * self.e - level) * D * sig ** 2 >= self.coupling(poles)


def _fixed_changes_rigorous(design: Design, target: float, caps: GainCaps, lmd: float):
    """New k, C, Υ per agent for the rigorous rates (k unchanged: it is in no rigorous term).

    With τ = target/2 (the rates are twice the coefficients, :mod:`mascot.verify.theorem1`):
    consensus 2[λ_min(C¹) − (λ̄¹+1)/2]/λ_max(Δ) ≥ target; final λ_min(Cⁿ) − 1/2 ≥ τ; the
    last filter λ_min((Υ^{n−1})⁻¹) − 1 ≥ τ. For q = 2..n−1 the virtual q and the filter
    q−1 share the coupling of theorem1 item 5: after it both are
    (v + f − √((v − f)² + σ²))/2 ≥ τ iff f > τ and v ≥ τ + σ²/(4(f − τ)); the cheapest
    scalar choice is f = 2τ + 1 (Υ = 1/(2τ + 2)), then v ≥ τ + σ²/(4(f − τ)) with the σ and
    f of the Υ actually chosen.
    """
    out, tau = {}, target / 2
    for ag in design.agents:
        n = len(ag.C)
        C, U = list(ag.C), list(ag.Upsilon)
        for q in range(1, n):  # Υ^q: coupled filters (q ≤ n−2) need f ≥ 2τ + 1, the last f ≥ τ
            need_f = 2 * tau + 1 if q <= n - 2 else tau
            w, V = np.linalg.eigh(U[q - 1])
            cap = 1 / (need_f + 1)
            if cap < caps.upsilon_min:
                return None, f"Υ_{ag.index}^{q} would fall below upsilon_min = {_g(caps.upsilon_min)}"
            U[q - 1] = V @ np.diag(np.minimum(w, cap)) @ V.T if w.max() > cap else U[q - 1]
        needs = {1: (target * lmd / 2 + (ag.g_bounds[0] + 1) / 2, "consensus rate")}
        for q in range(2, n):
            inv = np.linalg.eigvalsh(np.linalg.inv(U[q - 2]))
            f, sig = float(inv[0]) - 1, float(inv[-1])
            needs[q] = (tau + sig ** 2 / (4 * (f - tau)) + (ag.g_bounds[q - 1] + 1) / 2, "virtual rate")
        if n >= 2:
            needs[n] = (tau + 0.5, "final rate")
        for q, (need, what) in needs.items():
            low = float(np.linalg.eigvalsh(C[q - 1])[0])
            if low < need:
                C[q - 1] = C[q - 1] + (need * (1 + 1e-9) - low) * np.eye(len(C[q - 1]))
                if float(np.linalg.eigvalsh(C[q - 1])[-1]) > caps.C_max:
                    return None, f"C_{ag.index}^{q} would exceed C_max = {_g(caps.C_max)} for the {what}"
        out[ag.index] = (ag.k, C, U)
    return out, []


def _fixed_changes(design: Design, target: float, caps: GainCaps, lmd: float):
    """New k, C, Υ per agent (None: unchanged) and the reasons, or a reason it fails."""
    out, why = {}, []
    for ag in design.agents:
        k = max(ag.k, float(target))
        C = list(ag.C)
        n = len(C)
        needs = {1: (k / 2 * lmd + (ag.g_bounds[0] + 1) / 2, "C1")}
        needs.update({q: (target + (ag.g_bounds[q - 1] + 1) / 2, "virtual term") for q in range(2, n)})
        if n >= 2:
            needs[n] = (target + 0.5, "final term")
        for q, (need, what) in needs.items():
            low = float(np.linalg.eigvalsh(C[q - 1])[0])
            if low < need:
                C[q - 1] = C[q - 1] + (need - low) * np.eye(len(C[q - 1]))
                if float(np.linalg.eigvalsh(C[q - 1])[-1]) > caps.C_max:
                    return None, f"C_{ag.index}^{q} would exceed C_max = {_g(caps.C_max)} for the {what}"
        U = []
        for q, Y in enumerate(ag.Upsilon, start=1):
            w, V = np.linalg.eigh(Y)
            cap = 1 / (target + 1)  # filter term λ_min(Υ⁻¹) − 1 ≥ target
            if cap < caps.upsilon_min:
                return None, f"Υ_{ag.index}^{q} would fall below upsilon_min = {_g(caps.upsilon_min)}"
            U.append(V @ np.diag(np.minimum(w, cap)) @ V.T if w.max() > cap else Y)
        out[ag.index] = (k, C, U)
    return out, why


def synth_gains(design: Design, *, target: float | None = None, caps: GainCaps = GainCaps(),
                a_max: float = A_MAX, pi_max: float = PI_MAX, solver: str = "clarabel",
                rigorous: bool = False) -> GainsResult:
    """Gains reaching a printed κ ≥ ``target`` (default: min k_i, if reachable within the caps).

    ``rigorous``: the rigorous rate of :func:`mascot.verify.theorem1.rigorous_terms` instead
    (same caps and log-ratio norm; the observer term is a generalised eigenvalue problem,
    decided per level by the LMI of :mod:`mascot.verify.lmi` and bisection).

    Returns the changes and the design-file :class:`~mascot.design.writer.Edit` objects;
    the caller loads the edited design and runs :func:`.constants.constants`.
    """

    caps = caps.resolve(design)
    if target is not None and not (math.isfinite(target) and target > 0):
        raise UsageError(f"expected a finite number > 0, found {target!r}", option="--target-kappa")
    lmd = graph_spectrum(design).lambda_max_delta
    bs = BlockSolver(bool(rigorous), float(a_max), float(pi_max), solver)
    searches = {}
    for ag in design.agents:
        for q, blk in blocks_of(ag):
            if blk.key() not in searches:
                gains = ag.observer.gains[q] if blk.K is not None else None
                Gam = ag.network.learning_gain[q] if blk.lam is not None else np.eye(1)
                rules = ag.network.rules if blk.lam is not None else 0
                searches[blk.key()] = _BlockSearch(blk, gains, Gam, rules, caps, bs)
    if target is None:
        target, why = default_target(design, caps, searches, lmd, rigorous=rigorous)
        if target is None:
            return GainsResult(float("nan"), False, (), (), why)
    fixed, why = (_fixed_changes_rigorous if rigorous else _fixed_changes)(design, target, caps, lmd)
    if fixed is None:
        return GainsResult(target, False, (), (), why, fixed_caps_certificate(why))
    level = target * (1 + 1e-6) + 1e-12
    plans = {k: s.best(level) for k, s in searches.items()}
    for k, plan in plans.items():
        if plan is None:
            blk = searches[k].blk
            agents = [ag.index for ag in design.agents for _, b in blocks_of(ag) if b.key() == k]
            q = next(q for ag in design.agents for q, b in blocks_of(ag) if b.key() == k)
            cert = gain_caps_certificate(searches[k], level, agents, q)
            return GainsResult(target, False, (), (), f"no gains within the caps bring the {blk.kind} block of "
                               f"agents {agents}, q = {q} to κ = {_g(target)}", cert)
    changes, edits = build_edits(design, fixed, plans, searches, target, rigorous=rigorous)
    return GainsResult(target, True, tuple(changes), tuple(edits), None)


def _block_max_at_caps(search) -> float:
    """The largest level of a block with λ, Γ at their caps and the best observer poles."""
    return max(search.level_at_caps(p) for p in [None] + (search.grid() if search.blk.K is not None else []))


def default_target(design: Design, caps, searches, lmd: float, rigorous: bool = False) -> tuple[float | None, str]:
    """min k_i (k is not raised by default), lowered to what the caps allow."""
    limits = [(min(ag.k for ag in design.agents), "min k_i")]
    if rigorous:  # the rigorous rates at the caps (twice the coefficients; consensus over λ_max(Δ))
        for ag in design.agents:
            n = len(ag.C)
            limits.append((2 * (caps.C_max - (ag.g_bounds[0] + 1) / 2) / lmd, "consensus rate at C_max"))
            if n >= 2:
                limits.append((2 * (caps.C_max - 0.5), "final rate at C_max"))
            if ag.Upsilon:
                limits.append((2 * (1 / caps.upsilon_min - 1) / (2 if n >= 3 else 1) - (1 if n >= 3 else 0),
                               "filter rate at upsilon_min"))
    for ag in design.agents if not rigorous else ():
        n = len(ag.C)
        if ag.k / 2 * lmd + (ag.g_bounds[0] + 1) / 2 > caps.C_max:
            return None, f"C1 for agent {ag.index} needs λ_min(C^1) above C_max = {_g(caps.C_max)}"
        limits += [(caps.C_max - (ag.g_bounds[q - 1] + 1) / 2, f"virtual term q = {q} at C_max") for q in range(2, n)]
        if n >= 2:
            limits.append((caps.C_max - 0.5, "final term at C_max"))
        if ag.Upsilon:
            limits.append((1 / caps.upsilon_min - 1, "filter term at upsilon_min"))
    target, why = min(limits)
    for s in searches.values():
        if s.best(target * (1 + 1e-6) + 1e-12) is None:
            top = _block_max_at_caps(s)
            if top < target:
                target, why = top * (1 - 1e-4), f"the {s.blk.kind} block at the gain caps"
    if not target > 0:
        return None, f"no positive κ within the gain caps ({why})"
    return target, why
