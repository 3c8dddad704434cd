"""``mascot refute --region``: a search inside Ω_p for states where a bounded signal exceeds its enclosure.

The region certificate (:mod:`mascot.verify.region`) rests on suprema s̄(p) of the
signals M of (77) needs, enclosed by interval arithmetic over Ω_p = {V ≤ p}. This is
their self-test: random states of Ω_p, then IPOPT on max |s|² inside it; a value above
s̄(p) would refute the enclosure, hence the certificate. Finding nothing is no proof.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mascot.verify.region import initial_level, region_model
from .ipopt_search import Interrupts, finite

__all__ = ["EnclosureTest", "RegionTest", "refute_region"]


@dataclass(frozen=True)
class EnclosureTest:
    """The search for one signal inside Ω_p: the largest |s| found against the enclosure s̄(p)."""

    kind: str
    agent: int
    subsystem: int
    bound: float
    found: float
    t: float
    exceeded: bool

    def to_json(self) -> dict:
        return {"kind": self.kind, "agent": self.agent, "subsystem": self.subsystem, "bound": finite(self.bound),
                "found": finite(self.found), "ratio": finite(self.found / self.bound) if self.bound else None,
                "t": finite(self.t), "exceeded": self.exceeded}


@dataclass(frozen=True)
class RegionTest:
    """``mascot refute --region``: a search inside Ω_p for states where a signal exceeds its enclosure."""

    level: float
    level_kind: str
    tests: tuple[EnclosureTest, ...]
    samples: int
    starts: int

    @property
    def refuted(self) -> bool:
        """Some signal exceeds its computed supremum: the enclosure (hence the certificate) is wrong."""
        return any(t.exceeded for t in self.tests)

    def to_json(self) -> dict:
        return {"level": finite(self.level), "level_kind": self.level_kind, "refuted": self.refuted,
                "samples": self.samples, "starts": self.starts, "signals": [t.to_json() for t in self.tests]}


def refute_region(design, report, *, samples: int = 2000, starts: int = 3, seed: int = 0, horizon: float = 1e3,
                  max_iter: int = 100, progress: Callable[[str], None] | None = None) -> RegionTest:
    """Search Ω_p = {V ≤ p} for states where a bounded signal exceeds s̄(p) (a self-test of the enclosures).

    p is the certified level p₀ of ``report`` (``check_design(design)``), or, without a
    certified region, V₀ (V at the initial states). For each signal: ``samples`` states of
    Ω_p (half on its boundary, t uniform in [0, ``horizon``]), then IPOPT from the best
    ``starts`` of them on max |s(t, Ψ(t, ξ))|² subject to ½ξᵀ𝐖ξ ≤ p (exact gradients). A
    value above s̄(p) (relative 10⁻⁹) refutes the enclosure. Signals that are constants (W*)
    are exact and not searched.
    """

    say = progress or (lambda s: None)
    model = region_model(design, report)
    ec = model.coordinates
    if report.region is not None and report.region.certified:
        level, kind = float(report.region.p0), "p0"
    else:
        level, kind = float(initial_level(model.lyap, model.loop)), "V0"
    say(f"region test: the suprema at p = {level:.4g}")
    sup = model.suprema([level])[:, 0]
    rng = np.random.default_rng(seed)
    n = ec.size
    L = np.linalg.cholesky((ec.weight + ec.weight.T) / 2)
    u = rng.standard_normal((samples, n))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.where(np.arange(samples) % 2 == 0, 1.0, rng.uniform(0, 1, samples) ** (1 / n))
    xi = np.sqrt(2 * level) * r[:, None] * np.linalg.solve(L.T, u.T).T
    ts = rng.uniform(0, horizon, samples)
    zeta = ca.SX.sym("zeta", n)
    Linv_T = np.linalg.inv(L.T)  # ξ = L⁻ᵀζ with |ζ|² ≤ 2p ⟺ ½ξᵀ𝐖ξ ≤ p
    out = []
    for j, c in enumerate(model.compiled):
        if c.value is None:  # a constant: exact
            out.append(EnclosureTest(c.kind, c.agent, c.subsystem, float(sup[j]), float(c.constant), 0.0, False))
            continue
        say(f"region test: {c.kind} of agent {c.agent}, q = {c.subsystem}")
        vals = np.asarray(c.value.map(samples)(ts[None, :], xi.T), dtype=float)
        norms = np.sqrt(np.sum(vals ** 2, axis=0))
        norms = np.where(np.isfinite(norms), norms, -np.inf)
        order = np.argsort(-norms)
        best = (float(norms[order[0]]), float(ts[order[0]]))
        expr = c.value(ec.t, ca.mtimes(ca.DM(Linv_T), zeta))
        nlp = {"x": ca.vertcat(ec.t, zeta), "f": -ca.sumsqr(expr), "g": ca.sumsqr(zeta)}
        solver = ca.nlpsol("mascot_region_test", "ipopt", nlp, {
            "ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": int(max_iter), "ipopt.sb": "yes",
            "ipopt.tol": 1e-10})
        for k in order[:starts]:
            x0 = np.r_[ts[k], L.T @ xi[k]]
            with Interrupts() as interrupts:
                try:
                    sol = solver(x0=x0, lbx=np.r_[0.0, -np.inf * np.ones(n)],
                                 ubx=np.r_[horizon, np.inf * np.ones(n)], lbg=0.0, ubg=2 * level)
                except RuntimeError:
                    interrupts.check()
                    continue
                interrupts.check()
            x = np.asarray(sol["x"], dtype=float).ravel()
            if float(np.sum(x[1:] ** 2)) > 2 * level:  # outside Ω_p (solver tolerance): not a counterexample
                x[1:] *= math.sqrt(2 * level / float(np.sum(x[1:] ** 2)))
            v = float(np.sqrt(np.sum(np.asarray(c.value(x[0], Linv_T @ x[1:]), dtype=float) ** 2)))
            if np.isfinite(v) and v > best[0]:
                best = (v, float(x[0]))
        out.append(EnclosureTest(c.kind, c.agent, c.subsystem, float(sup[j]), best[0], best[1],
                                 bool(best[0] > float(sup[j]) * (1 + 1e-9))))
    return RegionTest(level, kind, tuple(out), int(samples), int(starts))
