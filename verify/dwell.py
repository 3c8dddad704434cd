r"""A dwell-time certificate: every schedule of a design's graphs that switches at most once per τ_d.

:mod:`.switching` certifies the one schedule a design states. A user who designs for a network
whose links come and go wants the converse statement: *which* schedules of these graphs are
safe. docs/check.md §5c derives it from the same three facts as §5b, for the class
𝒮(τ_d) of schedules that start in the design's graph at t = 0 (mode 1), switch among its
graphs in any order, and keep every two switches at least τ_d apart:

1. within a mode V̇_σ ≤ −κ_σV_σ + M_σ(p) on Ω_p^σ, so V̇ ≤ −κV + M(p) with κ = min κ_σ and
   M(p) = max M_σ(p);
2. at a switch σ → σ', V_σ'⁺ ≤ μV_σ⁻, where now μ is the largest jump factor over *every*
   ordered pair of distinct graphs (any order is allowed);
3. switches at least τ_d apart give N(t, s) ≤ 1 + (t − s)/τ_d: the average dwell time bound
   with N₀ = 1 and τ_a = τ_d (Hespanha & Morse 1999), so
   V(t) ≤ μ[e^{−λ(t−s)}V(s) + M(p)/λ] with λ = κ − ln μ/τ_d.

A level p ≥ V₀ (V₀ in mode 1's V) is invariant for the whole class when
μ(V₀ + M(p)/λ) ≤ p. For p > μV₀ this reads λ ≥ μM(p)/(p − μV₀), i.e.

.. math:: \tau_d \ge \tau(p) = \frac{\ln\mu}{\kappa - \mu M(p)/(p - \mu V_0)}
          \quad\text{when } \kappa > \mu M(p)/(p - \mu V_0),

so the smallest dwell time certified on the grid of levels is τ_min = min_p τ(p), in closed
form, and the certificate at a τ_d ≥ τ_min re-evaluates the inequality itself (the algebra
is not trusted). The bounds a user reads: |y_i − y^d| ≤ max_σ √(2p[𝐑_σ⁻¹]_ii) at all times,
and ultimately (t → ∞, V ≤ μM(p)/λ) max_σ √(2p_∞[𝐑_σ⁻¹]_ii) with p_∞ = min(p, μM(p)/λ).
μ = 1 (one graph, or jumps that never raise V) makes τ_min = 0: any schedule.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mascot.design.resolved import Design

__all__ = ["DwellCertificate", "dwell_certificate", "MAX_MODES"]

#: Above this many distinct graphs the m(m − 1) jump factors are not computed.
MAX_MODES = 12


@dataclass(frozen=True, eq=False)
class DwellCertificate:
    """What :func:`dwell_certificate` established for the class 𝒮(τ_d) (module notes)."""

    certified: bool
    reason: str
    modes: int = 0
    mu: float = math.nan
    """The largest jump factor over every ordered pair of distinct graphs."""
    kappa: float = math.nan
    tau_min: float = math.inf
    """The smallest dwell time τ_d certified (inf: none on the levels tried)."""
    tau: float = math.nan
    """The dwell time the level and bounds below are for (τ_min, or the one asked for)."""
    p: float | None = None
    p_final: float | None = None
    V0: float | None = None
    tracking_bound: tuple[float, ...] = ()
    tracking_bound_final: tuple[float, ...] = ()
    consensus_bound_final: tuple[float, ...] = ()
    """Ultimately, the bound of |z_i¹|: the largest over the graphs."""
    seconds: float = 0.0

    def to_json(self) -> dict:
        num = (lambda x: None if x is None or not math.isfinite(float(x)) else float(x))
        return {"certified": self.certified, "reason": self.reason or None, "modes": self.modes, "mu": num(self.mu),
                "kappa": num(self.kappa), "tau_min": num(self.tau_min), "tau": num(self.tau), "p": num(self.p),
                "p_final": num(self.p_final), "V0": num(self.V0),
                "tracking_bound": [num(v) for v in self.tracking_bound],
                "tracking_bound_final": [num(v) for v in self.tracking_bound_final]}


def _tau_of_levels(mu: float, kappa: float, V0: float, grid: np.ndarray, M: np.ndarray) -> np.ndarray:
    """τ(p) of the module notes on every level (inf where no τ_d makes the level invariant)."""
    out = np.full(grid.size, math.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = grid - mu * V0
        need = np.where(room > 0, mu * M / room, math.inf)
        denom = kappa - need
        ok = (room > 0) & np.isfinite(M) & (denom > 0)
        out[ok] = (math.log(mu) / denom[ok]) if mu > 1 else 0.0
    return out


def dwell_certificate(design: Design, *, check, tau: float | None = None, switching=None,
                      progress: Callable[[str], None] | None = None) -> DwellCertificate:
    """The dwell-time certificate of the module notes for ``design``'s graphs; ``check`` is ``check_design``.

    Parameters
    ----------
    design : Design
        A design whose faults only switch its graph (:func:`.switching.is_switching`).
    check : callable
        :func:`mascot.verify.check.check_design` (passed in: this module sits below it).
    tau : float, optional
        The dwell time to certify (the level and bounds are for it); default τ_min.
    switching : SwitchingCertificate, optional
        The design's schedule certificate: its checked modes, its jump factors and its levels' suprema are
        reused (the same computations of the same modes).
    progress : callable(str), optional

    Returns
    -------
    DwellCertificate
        ``certified`` when the class 𝒮(τ) (τ = ``tau`` or τ_min) is certified.
    """
    from .region import error_bounds, leader_bound
    from .switching import first_rate_gap, jump_factor, level_suprema, mode_coordinates, schedule_modes

    start = time.perf_counter()
    say = progress or (lambda s: None)
    modes, schedule = ((list(switching.modes), list(switching.schedule)) if switching is not None
                       and switching.modes else schedule_modes(design, check))

    def refuse(reason: str, **kw) -> DwellCertificate:
        return DwellCertificate(False, reason, len(modes), seconds=time.perf_counter() - start, **kw)

    if len(modes) > MAX_MODES:
        return refuse(f"{len(modes)} distinct graphs: the {len(modes) * (len(modes) - 1)} jump factors of a "
                      f"dwell-time certificate are computed for at most {MAX_MODES}")
    gap = first_rate_gap(modes)
    if gap:
        return refuse(gap)
    kappa = min(m.kappa for m in modes)
    say(f"dwell time: the jump factors between every pair of {len(modes)} graphs")
    known = {} if switching is None else {(a, b): mu for a, b, mu in switching.jumps}
    coords: dict = {}

    def factor(a, b) -> float:
        if (a.index, b.index) in known:
            return known[(a.index, b.index)]
        for m in (a, b):
            if m.index not in coords:
                coords[m.index] = mode_coordinates(m)
        return jump_factor(coords[a.index], coords[b.index])

    try:
        mu = max([1.0, *(factor(a, b) for a in modes for b in modes if a is not b)])
    except ValueError as exc:
        return refuse(f"no jump factor: {exc}", kappa=kappa)
    levels = None if switching is None else switching.levels
    lv = levels if levels is not None else level_suprema(modes, modes[schedule[0][2] - 1])
    taus = _tau_of_levels(mu, kappa, lv.V0, lv.grid, lv.M)
    tau_min = float(np.min(taus))
    base = dict(mu=mu, kappa=kappa, tau_min=tau_min, V0=lv.V0)
    if not math.isfinite(tau_min):
        return refuse(f"at every level p tried, μM(p)/(p − μV₀) ≥ κ = {kappa:.4g} (μ = {mu:.4g} over every pair "
                      f"of graphs, V₀ = {lv.V0:.4g})", **base)
    want = tau_min * (1 + 1e-9) if tau is None else float(tau)
    if want < tau_min:
        return refuse(f"a dwell time of {want:.4g} s is below the smallest certified, τ_min = {tau_min:.4g} s",
                      tau=want, **base)
    lam = kappa - (math.log(mu) / want if mu > 1 and want > 0 else 0.0)
    ok = np.flatnonzero((lam > 0) & (mu * (lv.V0 + lv.M / lam) <= lv.grid))  # the inequality itself, re-evaluated
    if not ok.size:
        return refuse(f"at τ_d = {want:.4g} s no level has μ(V₀ + M(p)/λ) ≤ p (rounding at τ_min)", tau=want, **base)
    p = float(lv.grid[ok[0]])
    p_final = min(p, (1 + 1e-9) * mu * float(lv.M[ok[0]]) / lam)
    Ybar = 0.0 if {a.variant for a in design.agents} == {"tracking"} else leader_bound(design)
    bounds = np.max([error_bounds(m.design, p, Ybar)[0] for m in modes], axis=0)
    final, final_z = (np.max(b, axis=0) for b in zip(*(error_bounds(m.design, p_final, Ybar) for m in modes)))
    return DwellCertificate(True, "", len(modes), tau=want, p=p, p_final=p_final,
                            tracking_bound=tuple(float(v) for v in bounds),
                            tracking_bound_final=tuple(float(v) for v in final),
                            consensus_bound_final=tuple(float(v) for v in final_z),
                            seconds=time.perf_counter() - start, **base)
