"""Verification of a design against the paper's Lemma 4 and Theorem 1.

- :mod:`.lemma4`: L(L̃) ≻ 0, λ_max(Δ), the identity (20).
- :mod:`.observer_lyapunov`: Hurwitz K_i^q and the Lyapunov equation (15).
- :mod:`.theorem1`: the κ terms of (77), condition C1, the rigorous rate (its derivation).
- :mod:`.m_constant`: M of (77), printed and rigorous, and the radii (79)-(82).
- :mod:`.agent_constants`: one agent's constants the rates and M are built from.
- :mod:`.proof_gaps`: the terms of V̇ that (72)-(77) do not print, and how each is covered.
- :mod:`.enclosure`, :mod:`.region`: sound interval enclosures, and the region certificate.
- :mod:`.check`: all of the above for one design (``mascot check``).
- :mod:`.lmi`: the semidefinite programs of synthesis (Clarabel, SCS fallback, re-checks).
- :mod:`.synth`: the proof's constants, or a certificate that none exist, and the smallest
  gain changes that reach a target κ (``mascot synth``).
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "ObserverEntry": ".check", "CheckReport": ".check", "check_design": ".check", "group_terms": ".check",
    "agent_list": ".check",
    "Lemma4Result": ".lemma4", "laplacian": ".lemma4", "check_lemma4": ".lemma4", "PD_RTOL": ".lemma4",
    "IDENTITY_TOL": ".lemma4",
    "ObserverCheck": ".observer_lyapunov", "check_observer": ".observer_lyapunov",
    "SPD_RTOL": ".observer_lyapunov",
    "Term": ".theorem1", "Condition": ".theorem1", "c1_condition": ".theorem1",
    "printed_terms": ".theorem1", "rigorous_terms": ".theorem1", "kappa": ".theorem1",
    "Bounds": ".m_constant", "ultimate_bounds": ".m_constant", "m_contributions": ".m_constant",
    "evaluate_M": ".m_constant", "Perturbation": ".m_constant", "Contribution": ".m_constant",
    "region_certificate": ".region", "RegionCertificate": ".region",
    "SOLVERS": ".lmi", "LMI_TOL": ".lmi", "Capacity": ".lmi", "Margin": ".lmi", "DualCheck": ".lmi",
    "solver_order": ".lmi", "observer_capacity": ".lmi", "limiting_margin": ".lmi", "check_dual": ".lmi",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
