"""Verification of a design against the paper's Lemma 4 and Theorem 1.

- :mod:`.lemma4`: graph validity, L(L̃) ≻ 0, λ_max(Δ), the identity (20).
- :mod:`.observer_lyapunov`: Hurwitz K_i^q and the Lyapunov equation (15).
- :mod:`.theorem1`: the κ terms of (77), condition C1, the rigorous rate, M.
- :mod:`.claims`: a paper's stated numbers against computed ones.
- :mod:`.check`: all of the above for one design (``mascot check``).
"""
