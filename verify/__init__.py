"""Verification of a design against the paper's Lemma 4 and Theorem 1.

- :mod:`.lemma4`: L(L̃) ≻ 0, λ_max(Δ), the identity (20).
- :mod:`.observer_lyapunov`: Hurwitz K_i^q and the Lyapunov equation (15).
- :mod:`.theorem1`: the κ terms of (77), condition C1, the rigorous rate, M.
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
    "Term": ".theorem1", "Condition": ".theorem1", "Bounds": ".theorem1", "c1_condition": ".theorem1",
    "printed_terms": ".theorem1", "rigorous_terms": ".theorem1", "kappa": ".theorem1",
    "ultimate_bounds": ".theorem1",
    "SOLVERS": ".lmi", "LMI_TOL": ".lmi", "Capacity": ".lmi", "Margin": ".lmi", "DualCheck": ".lmi",
    "solver_order": ".lmi", "observer_capacity": ".lmi", "limiting_margin": ".lmi", "check_dual": ".lmi",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
