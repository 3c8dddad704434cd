"""Verification of a design against the paper's Lemma 4 and Theorem 1.

- :mod:`.lemma4`: graph validity, L(L̃) ≻ 0, λ_max(Δ), the identity (20).
- :mod:`.observer_lyapunov`: Hurwitz K_i^q and the Lyapunov equation (15).
- :mod:`.theorem1`: the κ terms of (77), condition C1, the rigorous rate, M.
- :mod:`.claims`: a paper's stated numbers against computed ones.
- :mod:`.check`: all of the above for one design (``mascot check``).
- :mod:`.lmi`: the semidefinite programs of synthesis (Clarabel, SCS fallback, re-checks).
- :mod:`.synth_constants`, :mod:`.synth_certificate`, :mod:`.synth_blocks`,
  :mod:`.synth_design`: the proof's constants per distinct block, or the certificate
  that none exist (``mascot synth``).
- :mod:`.synth_gains`, :mod:`.synth_gains_edits`: the smallest gain changes that reach
  a target κ (``mascot synth --gains``).
"""
