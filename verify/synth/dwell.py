r"""Synthesis for a dwell time: the virtual-control gains C^q that certify every schedule switching at most once per τ_d.

The dwell-time certificate of :mod:`mascot.verify.dwell` (docs/check.md §5c) needs
τ_d ≥ τ_min = min_p ln μ/(κ − μM(p)/(p − μV₀)). The gains C^q move both sides: the rate κ
of every graph grows with C¹ (the consensus terms 2[λ_min(C¹) − …]), and so does the jump
factor μ when n ≥ 2 (at a switch ε¹ = ᾱ¹ − α¹ jumps by C¹Δz¹, so μ grows like |C¹|²), while
for n = 1 nothing but z¹ jumps and μ does not depend on C. The trade-off is not monotone
in general, so the search is a scan, and the check decides:

* candidates: C¹ times s, and (n ≥ 2) every C^q times s, for s = 2^k, k = ±1, …, ±K
  (:data:`STEPS`), tried in order of |k| (the smallest change first);
* each candidate is checked (:func:`mascot.verify.check.check_design`, whose dwell
  certificate is then re-evaluated at τ_d itself);
* the first |k| with a certified candidate wins (the smaller tracking bound between its
  candidates); the design's own gains win when they already meet τ_d.

Without a certified candidate the result names the smallest τ_min reached.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from mascot.design.resolved import Design
from mascot.design.writer import Edit, toml_gain

__all__ = ["DwellSynthesis", "synth_dwell", "STEPS", "scaled_gains"]

#: s = 2^k for k = ±1 … ±STEPS.
STEPS = 6


@dataclass(frozen=True, eq=False)
class DwellSynthesis:
    """The gains the dwell time asked for (or the best tried), and every candidate (label, s, τ_min, certified)."""

    target: float
    design: Design
    certificate: object
    scale: float
    which: str
    tried: tuple[tuple[str, float, float, bool], ...]
    reason: str = ""

    @property
    def certified(self) -> bool:
        return bool(self.certificate is not None and self.certificate.certified)

    def edits(self, source: Design) -> list[Edit]:
        """``controller.C`` where the gains changed (nothing when the design's own gains were kept)."""
        if self.scale == 1.0:
            return []
        return [Edit("controller", "C", {a.index: [toml_gain(c) for c in a.C] for a in self.design.agents},
                     f"{self.which} × {self.scale:g} for a dwell time of {self.target:g} s (docs/check.md §5c)")]


def scaled_gains(design: Design, s: float, every: bool) -> Design:
    """``design`` with C¹ (``every``: every C^q) of every agent times ``s``."""
    agents = tuple(replace(a, C=tuple(np.asarray(c, dtype=float) * (s if q == 0 or every else 1.0)
                                      for q, c in enumerate(a.C))) for a in design.agents)
    return replace(design, agents=agents)


def synth_dwell(design: Design, tau: float, *, check, progress: Callable[[str], None] | None = None
                ) -> DwellSynthesis:
    """Gains for the dwell time ``tau`` (module notes); ``check`` is :func:`mascot.verify.check.check_design`."""
    from mascot.verify.dwell import dwell_certificate

    say = progress or (lambda s: None)
    n = design.system.order
    families = [("C¹", False)] + ([("every C^q", True)] if n >= 2 else [])
    tried: list[tuple[str, float, float, bool]] = []
    best_tau: tuple[float, Design, object, float, str] | None = None

    def attempt(label: str, s: float, every: bool):
        nonlocal best_tau
        trial = design if s == 1.0 else scaled_gains(design, s, every)
        say(f"dwell time {tau:g} s: {label} × {s:g}")
        rep = check(trial, region=False)
        cert = (dwell_certificate(trial, check=check, tau=tau) if rep.rate_sound else None)
        tmin = math.inf if cert is None else cert.tau_min
        ok = bool(cert is not None and cert.certified)
        tried.append((label, s, tmin, ok))
        if best_tau is None or tmin < best_tau[0]:
            best_tau = (tmin, trial, cert, s, label)
        return (trial, cert) if ok else None

    own = attempt("the design's gains", 1.0, False)
    if own is not None:
        return DwellSynthesis(tau, own[0], own[1], 1.0, "the design's gains", tuple(tried))
    for k in range(1, STEPS + 1):
        found = []
        for s in (2.0 ** k, 2.0 ** -k):
            for label, every in families:
                got = attempt(label, s, every)
                if got is not None:
                    found.append((max(got[1].tracking_bound), got, s, label))
        if found:
            _, (trial, cert), s, label = min(found, key=lambda f: f[0])
            return DwellSynthesis(tau, trial, cert, s, label, tuple(tried))
    tmin, trial, cert, s, label = best_tau
    reason = (f"no gain scaling 2^±1…2^±{STEPS} of C¹ or every C^q certifies a dwell time of {tau:g} s; "
              + (f"the smallest τ_min reached is {tmin:.4g} s ({label} × {s:g})" if math.isfinite(tmin) else
                 "no candidate certifies any dwell time"
                 + (f" ({cert.reason})" if cert is not None and cert.reason else "")))
    return DwellSynthesis(tau, design, None, 1.0, "", tuple(tried), reason)
