r"""`mascot synth`: the free constants P_i^q, a_i^q, b_i^q, π_i^q of Theorem 1 for fixed gains.

The paper never states the constants its proof needs. :func:`synth_constants` maximises
κ of (77) (or the rigorous rate, ``rigorous=True``) over them, or, when ``[analysis.bounds]``
bounds every unknown constant, minimises the ultimate bound sqrt(2M/κ) of (80) instead:
a and π also enlarge M, so both are capped (:data:`A_MAX`, :data:`PI_MAX`).

The problem decomposes per block (:mod:`.blocks`): κ is the minimum of the fixed
terms and of each block's own terms; M is a sum over blocks. Each distinct block is solved
once. Every P is re-checked with numpy (P ≻ 0, the Schur LMI ⪰ 0 within
:data:`~.lmi.LMI_TOL`) and κ is re-evaluated with :mod:`.theorem1` on the constants found.
When κ ≤ 0 a :class:`~.certificate.Certificate` says why no constants exist.

References
----------
Jin et al. (2023), eqs. (14), (15), (74), (76)-(80).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.optimize

from mascot.design.resolved import AgentSpec, Design
from mascot.kernel.errors import DesignError, SolverError

from mascot.verify.lmi import LMI_TOL
from mascot.verify.observer_lyapunov import SPD_RTOL
from .blocks import Block, BlockSolver, Choice
from .design_blocks import (GraphSpectrum, agent_signature, apply_constants, blocks_of, bounds_given,
                            graph_spectrum)
from .certificate import Certificate, certify
from mascot.verify.proof_gaps import perturbations
from mascot.verify.theorem1 import Condition, Term, c1_condition, kappa, printed_terms, rigorous_terms
from mascot.verify.m_constant import design_bound, evaluate_M, m_contributions, ultimate_bounds

__all__ = ["A_MAX", "PI_MAX", "BlockConstants", "ConstantsResult", "GraphSpectrum", "graph_spectrum",
           "synth_constants", "apply_constants"]

A_MAX = 100.0
"""Default cap on a_i^q: it weighs β² in M (76); 100 makes 1/a ≤ 0.01 negligible in c."""
PI_MAX = 100.0
"""Default cap on π_i^q: it weighs λ‖W*‖²/2 in M (74); 100 keeps 1 − 1/(2π) ≥ 0.995."""


@dataclass(frozen=True, eq=False)
class BlockConstants:
    """The constants of one agent and subsystem (None where they do not enter)."""

    agent: int
    subsystem: int
    kind: str
    a: float | None
    b: float | None
    pi: float | None
    P: np.ndarray | None
    Q: np.ndarray | None
    level: float


@dataclass(frozen=True, eq=False)
class ConstantsResult:
    """What :func:`synth_constants` found; ``design`` carries the constants in its analysis."""

    design: Design
    objective: str
    minimised: str
    feasible: bool
    kappa: float | None
    kappa_rigorous: float | None
    binding: Term | None
    binding_rigorous: Term | None
    terms: list[Term]
    terms_rigorous: list[Term]
    conditions: list[Condition]
    bound: float | None
    constants: tuple[BlockConstants, ...]
    certificate: Certificate | None
    solver: str
    a_max: float
    pi_max: float
    distinct_blocks: int
    solves: int


def _bare(agent: AgentSpec) -> AgentSpec:
    return replace(agent, observer=None, network=None)


def _recheck(blk: Block, ch: Choice, rigorous: bool) -> None:
    """P ≻ 0 and the Schur LMI of the block at its level, with numpy eigenvalues."""
    P, K, n = ch.P, blk.K, blk.K.shape[0]
    lam = np.linalg.eigvalsh(P)
    if not (lam[-1] > 0 and lam[0] > SPD_RTOL * lam[-1]):
        raise SolverError(f"re-check: P is not positive definite (eigenvalues {lam[0]:.3g} .. {lam[-1]:.3g})")
    shift = ch.level * P if rigorous else ch.level * np.eye(n)
    top = -(K.T @ P + P @ K) - 0.5 * np.eye(n) - shift  # (76)-(77), S − ℓP or S − ℓI
    M = np.block([[top, math.sqrt(ch.c) * P], [math.sqrt(ch.c) * P, np.eye(n)]])
    low = float(np.linalg.eigvalsh((M + M.T) / 2)[0])
    if low < -LMI_TOL * max(1.0, float(np.linalg.norm(M, 2))):
        raise SolverError(f"re-check: the LMI matrix has eigenvalue {low:.3g} < 0 (tolerance {LMI_TOL:g})")


def synth_constants(design: Design, *, a_max: float = A_MAX, pi_max: float = PI_MAX, rigorous: bool = False,
                    solver: str = "clarabel") -> ConstantsResult:
    """Find the constants of Theorem 1 for a design's gains.

    Parameters
    ----------
    design : Design
    a_max, pi_max : float
        Caps on a_i^q and π_i^q (π_max > 1/2: below it the leakage term is never positive).
    rigorous : bool
        Optimise the rate that follows from V (68) (:func:`~.theorem1.rigorous_terms`)
        instead of the printed κ.
    solver : {"clarabel", "scs"}
        The first solver tried; the other is the fallback.

    Returns
    -------
    ConstantsResult

    Raises
    ------
    DesignError
        Bad caps or solver name.
    SolverError
        Both solvers failed, or a returned P failed its re-check.
    """
    for name, v, low in (("--a-max", a_max, 0.0), ("--pi-max", pi_max, 0.5)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > low):
            raise DesignError(f"expected a finite number > {low:g}, found {v!r}", key=name)
    lem = graph_spectrum(design)
    lmd = lem.lambda_max_delta
    bs = BlockSolver(rigorous, float(a_max), float(pi_max), solver)
    perturbed = perturbations(design) if rigorous else {}  # theorem1 item 6, as check_design
    groups: dict[bytes, list[AgentSpec]] = {}
    for ag in design.agents:  # identical agents: evaluated once, on the first of them
        groups.setdefault(agent_signature(ag, perturbed.get(ag.index, ())), []).append(ag)
    reps = [members[0] for members in groups.values()]
    fixed = [t for ag in reps for t in (rigorous_terms(_bare(ag), {}, lmd, perturbed=_qs(perturbed, ag))
                                        if rigorous else printed_terms(_bare(ag), {}))]
    conditions = []
    for members in groups.values():
        c = c1_condition(members[0], lmd)
        conditions += [replace(c, agent=ag.index) for ag in members]
    conditions.sort(key=lambda c: c.agent)
    kappa_fixed = min(t.value for t in fixed)

    rep_blocks = {ag.index: blocks_of(ag) for ag in reps}
    distinct: dict[tuple, tuple[Block, list[int], int]] = {}
    counts: dict[tuple, int] = {}
    for members in groups.values():
        for q, blk in rep_blocks[members[0].index]:
            k = blk.key()
            distinct.setdefault(k, (blk, [], q))[1].extend(ag.index for ag in members)
            counts[k] = counts.get(k, 0) + len(members)
    for blk, agents, _ in distinct.values():
        agents.sort()
    top = {k: bs.max_level(blk) for k, (blk, _, _) in distinct.items()}
    t_max = min([kappa_fixed, *top.values()])
    M0 = _fixed_M(design, perturbed, rigorous)  # the parts of M no block's constants change
    use_M = t_max > 0 and M0 is not None and bounds_given(design) and bool(distinct)
    level = _best_level(M0, distinct, counts, bs, t_max) if use_M else None
    choices = {k: bs.choose(blk, level if use_M else top[k], use_M) for k, (blk, _, _) in distinct.items()}
    Qs = {}
    for k, (blk, _, _) in distinct.items():
        ch = choices[k]
        if ch is not None and ch.P is not None:
            _recheck(blk, ch, rigorous)
            Q = -(blk.K.T @ ch.P + ch.P @ blk.K)  # (15)
            Qs[k] = (Q + Q.T) / 2

    constants = []
    for members in groups.values():
        for q, blk in rep_blocks[members[0].index]:
            ch = choices[blk.key()]
            if ch is not None:
                constants += [BlockConstants(ag.index, q, blk.kind, ch.a, ch.b, ch.pi, ch.P, Qs.get(blk.key()), ch.level)
                              for ag in members]
    constants.sort(key=lambda c: (c.agent, c.subsystem))
    new = apply_constants(design, constants)
    return _evaluate(new, constants, [new.agents[ag.index - 1] for ag in reps], fixed, conditions, distinct, bs,
                     lem, use_M, perturbed)


def _qs(perturbed: dict, agent: AgentSpec) -> set[int]:
    return {p.subsystem for p in perturbed.get(agent.index, ())}


def _fixed_M(design: Design, perturbed: dict, rigorous: bool) -> float | None:
    """The filter and perturbation parts of M (m_constant.m_contributions), None when a bound is not given."""
    parts = [c for ag in design.agents for c in m_contributions(_bare(ag), rigorous=rigorous,
                                                                perturbations=perturbed.get(ag.index, ()))]
    M = evaluate_M(parts, design_bound(design.agents))
    return None if M is None else float(M)


def _best_level(M0: float, distinct, counts, bs: BlockSolver, t_max: float) -> float:
    """The level minimising M/level, M the (77) sum (quasi-convex: M is convex in the level)."""

    def ratio(t: float) -> float:
        total = M0
        for k, (blk, _, _) in distinct.items():
            ch = bs.choose(blk, t, True)
            if ch is None:
                return math.inf
            total += counts[k] * ch.cost
        return total / t

    res = scipy.optimize.minimize_scalar(ratio, bounds=(t_max * 1e-6, t_max), method="bounded",
                                         options={"xatol": 1e-10 * t_max})
    return min((float(res.x), t_max), key=ratio)


def _evaluate(new: Design, constants, reps, fixed, conditions, distinct, bs, lem, use_M,
              perturbed: dict) -> ConstantsResult:
    P = {(c.agent, c.subsystem): c.P for c in constants if c.P is not None}
    terms, terms_r, undefined = [], [], False
    for ag in reps:  # κ terms of (77) re-evaluated on the constants found
        obs = ag.observer.subsystems if ag.observer else ()
        Pa = {q: P[(ag.index, q)] for q in obs if (ag.index, q) in P}
        if len(Pa) < len(obs):
            undefined = True
            continue
        terms += printed_terms(ag, Pa)
        terms_r += rigorous_terms(ag, Pa, lem.lambda_max_delta, perturbed=_qs(perturbed, ag))
    kap, bind = kappa(terms) if terms and not undefined else (None, None)
    kap_r, bind_r = kappa(terms_r) if terms_r and not undefined else (None, None)
    goal = kap_r if bs.rigorous else kap
    # C1 gates the printed κ only (check_design: the rigorous rate holds the consensus rate itself)
    feasible = bool(goal is not None and goal > 0 and (bs.rigorous or all(c.holds for c in conditions)))
    bound = None
    if feasible and use_M:
        b = ultimate_bounds(new.agents, P, goal, lem.lambda_min, lem.lambda_max, rigorous=bs.rigorous,
                            perturbations=perturbed)
        bound = None if b is None else b.z_radius
    cert = None if feasible else certify(fixed, conditions, distinct, bs)
    if not feasible and cert is None:
        raise SolverError("κ ≤ 0 at the constants found although every block reaches a positive level "
                          "(a numerical inconsistency)")
    return ConstantsResult(
        design=new, objective="rigorous" if bs.rigorous else "printed", minimised="bound" if use_M else "kappa",
        feasible=feasible, kappa=kap, kappa_rigorous=kap_r, binding=bind, binding_rigorous=bind_r,
        terms=terms, terms_rigorous=terms_r, conditions=conditions, bound=bound, constants=tuple(constants),
        certificate=cert, solver=", ".join(sorted(bs.solvers)) or "none (no LMI needed)",
        a_max=bs.a_max, pi_max=bs.pi_max, distinct_blocks=len(distinct), solves=bs.solves)
