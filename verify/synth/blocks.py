r"""One agent's observer/network subsystem as a block of Theorem 1, and its scalar search.

A block is subsystem q of agent i with an observer (K of (14)), a network (λ, Γ), or both
(then coupled through b and s = Σ_ℓ ι λ_max(Γ⁻¹k^{qℓT}k^{qℓ}Γ⁻¹) of (76)). Its terms of κ
depend only on its own P, a, b, π, so the problem decomposes per block and each distinct
block (:meth:`Block.key`: its numbers) is solved once; :mod:`.design_blocks` extracts blocks from a design.

At a level ℓ (the value every term of the block must reach) the block is feasible iff

* observer: 1/a + 1/b ≤ c_max(ℓ), with c_max = φ*(K)/(1/2 + ℓ) as printed and
  c_max = 2φ*(K + (ℓ/2)I) for the rigorous rate (:mod:`.lmi`);
* network: λ(e₁ − e₂/(2π)) − bs ≥ ν, with e₁ = e₂ = 1, ν = ℓ as printed and
  e₁ = λ_min(Γ⁻¹), e₂ = λ_max(Γ⁻¹), ν = ℓ/2 for the rigorous rate.

Monotonicity fixes the rest: the observer term improves as 1/a + 1/b falls, the network
term as b falls and π grows, so at the best level a = a_max, π = π_max and only b
remains, in [b_lo, b_hi] with b_lo = 1/(c_max − 1/a_max), b_hi = (λ(e₁ − e₂/(2π_max)) − ν)/s.
The best level is found by bisection (feasibility is monotone in ℓ). When bounds are
given, :meth:`BlockSolver.choose` minimises the block's part of M, aβ² + λe₂π‖W*‖²/2
(convex in b once a = 1/(c_max − 1/b), π = λe₂/(2(λe₁ − ν − bs)) are eliminated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from mascot.verify.lmi import Capacity, observer_capacity

__all__ = ["Block", "Choice", "BlockSolver"]

@dataclass(frozen=True, eq=False)
class Block:
    """The numbers of one block; ``kind`` is ``"observer"``, ``"network"`` or ``"both"``."""

    kind: str
    K: np.ndarray | None
    s: float
    lam: float | None
    g_min: float | None
    g_max: float | None
    beta: float | None
    weight: float | None

    def key(self) -> tuple:
        K = None if self.K is None else (self.K.shape, self.K.tobytes())
        return (self.kind, K, self.s, self.lam, self.g_min, self.g_max, self.beta, self.weight)

    def abscissa(self) -> float:
        """Largest real part of an eigenvalue of K."""
        return float(np.linalg.eigvals(self.K).real.max())


@dataclass(frozen=True)
class Choice:
    """Constants for one block at ``level``; ``c`` = 1/a (+ 1/b), P = R/c; ``cost`` its part of M."""

    level: float
    a: float | None
    b: float | None
    pi: float | None
    c: float | None
    P: np.ndarray | None
    cost: float


class BlockSolver:
    """Levels and constants of blocks for one objective (printed or rigorous) and caps."""

    def __init__(self, rigorous: bool, a_max: float, pi_max: float, solver: str):
        self.rigorous, self.a_max, self.pi_max, self.solver = rigorous, a_max, pi_max, solver
        self._caps: dict[tuple, Capacity] = {}
        self.solvers: set[str] = set()
        self.solves = 0

    # -- the two scalar reductions -------------------------------------------------
    def capacity(self, K: np.ndarray, level: float) -> Capacity:
        shift = level / 2 if self.rigorous else 0.0
        key = (K.tobytes(), K.shape, shift)
        if key not in self._caps:
            self._caps[key] = observer_capacity(K + shift * np.eye(K.shape[0]), self.solver)
            self.solvers.add(self._caps[key].solver)
            self.solves += 1
        return self._caps[key]

    def c_max(self, blk: Block, level: float) -> tuple[float, np.ndarray | None]:
        """The largest c = 1/a + 1/b for which the observer term reaches ``level``, and R."""
        if self.rigorous:
            if blk.abscissa() + level / 2 >= 0:
                return 0.0, None
            cap = self.capacity(blk.K, level)
            return 2 * cap.phi, cap.R  # S − ℓP ⪰ 0 iff φ*(K + ℓ/2 I) ≥ c/2
        if not level > -0.5 or blk.abscissa() >= 0:
            return (math.inf if level <= -0.5 else 0.0), None
        cap = self.capacity(blk.K, 0.0)
        return max(cap.phi, 0.0) / (0.5 + level), cap.R  # (77): φ*/c − 1/2 ≥ ℓ

    def net_terms(self, blk: Block) -> tuple[float, float, float]:
        """λe₁, λe₂ and ν per unit level of the network term."""
        if self.rigorous:
            return blk.lam * blk.g_min, blk.lam * blk.g_max, 0.5  # (37), (46), (55), (64)
        return blk.lam, blk.lam, 1.0  # (74)

    def _b_range(self, blk: Block, level: float, cm: float) -> tuple[float, float] | None:
        if not cm > 1 / self.a_max:
            return None
        le1, le2, nu = self.net_terms(blk)
        b_lo = 1 / (cm - 1 / self.a_max)
        b_hi = (le1 - le2 / (2 * self.pi_max) - nu * level) / blk.s if blk.s > 0 else math.inf
        return (b_lo, b_hi) if b_lo <= b_hi else None

    # -- feasibility and the best level -----------------------------------------------
    def feasible(self, blk: Block, level: float) -> bool:
        if blk.kind == "network":
            le1, le2, nu = self.net_terms(blk)
            return le1 - nu * level >= le2 / (2 * self.pi_max)
        cm, _ = self.c_max(blk, level)
        if blk.kind == "observer":
            return cm >= 1 / self.a_max and cm > 0
        return self._b_range(blk, level, cm) is not None

    def max_level(self, blk: Block) -> float:
        """The largest level the block reaches within the caps (bisection)."""
        le1, le2, nu = self.net_terms(blk) if blk.lam is not None else (math.inf, 0.0, 1.0)
        net_top = (le1 - le2 / (2 * self.pi_max)) / nu
        if blk.kind == "network":
            return net_top
        if blk.abscissa() >= 0:
            return -0.5 if not self.rigorous else -math.inf
        hi = -2 * blk.abscissa() if self.rigorous else self.capacity(blk.K, 0.0).phi * self.a_max - 0.5
        hi = min(hi, net_top)
        lo = 0.0 if self.rigorous else -0.5 + 1e-9
        step = 1.0
        while not self.feasible(blk, lo):
            lo, hi = lo - step, lo
            step *= 2
            if step > 2 ** 60:
                return -math.inf
        hi = hi + 1e-9 * max(1.0, abs(hi))
        if self.feasible(blk, hi):
            return hi
        for _ in range(200):
            if hi - lo <= 1e-12 * max(1.0, abs(lo), abs(hi)):
                break
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if self.feasible(blk, mid) else (lo, mid)
        return lo

    # -- constants at a level ----------------------------------------------------------
    def choose(self, blk: Block, level: float, minimise_M: bool) -> Choice | None:
        """Constants reaching ``level``: a = a_max, π = π_max unless ``minimise_M``."""
        le1, le2, nu = self.net_terms(blk) if blk.lam is not None else (0.0, 0.0, 1.0)
        beta2 = (blk.beta or 0.0) ** 2
        omega = le2 * (blk.weight or 0.0) ** 2 / 2  # (74): λπ/2 ‖W*‖² (rigorous: ×λ_max(Γ⁻¹))
        pi_of = (lambda b: le2 / (2 * (le1 - nu * level - b * blk.s))) if blk.lam is not None else None
        if blk.kind == "network":
            if not self.feasible(blk, level):
                return None
            pi = pi_of(0.0) if minimise_M and omega > 0 else self.pi_max
            return Choice(level, None, None, pi, None, None, omega * pi)
        cm, R = self.c_max(blk, level)
        if R is None or not cm > 0:
            return None
        if blk.kind == "observer":
            if cm < 1 / self.a_max:
                return None
            a = 1 / cm if minimise_M and beta2 > 0 else self.a_max
            return Choice(level, a, None, None, 1 / a, R * a, beta2 * a)
        rng = self._b_range(blk, level, cm)
        if rng is None:
            return None
        b_lo, b_hi = rng
        if b_hi == math.inf:
            b_hi = 4 * b_lo
        a_of = lambda b: 1 / (cm - 1 / b)  # noqa: E731
        use_a, use_pi = minimise_M and beta2 > 0, minimise_M and omega > 0
        cost = lambda b: (beta2 * a_of(b) if use_a else 0.0) + (omega * pi_of(b) if use_pi else 0.0)  # noqa: E731
        if (use_a or use_pi) and b_hi > b_lo:
            res = scipy.optimize.minimize_scalar(cost, bounds=(b_lo, b_hi), method="bounded",
                                                 options={"xatol": 1e-12 * b_hi})
            b = min((b_lo, b_hi, float(res.x)), key=cost)
        else:
            b = math.sqrt(b_lo * b_hi) if b_lo > 0 else b_hi
        a = min(a_of(b), self.a_max) if use_a else self.a_max
        pi = min(pi_of(b), self.pi_max) if use_pi else self.pi_max
        c = 1 / a + 1 / b
        return Choice(level, a, b, pi, c, R / c, beta2 * a + omega * pi)
