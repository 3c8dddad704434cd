"""`mascot check`: does a design satisfy Theorem 1 as printed, and how much follows?

Runs, for a resolved :class:`~mascot.design.resolved.Design`:

1. Lemma 4 on the graph (:mod:`.lemma4`);
2. for every agent and observer subsystem, K_i^q of (14) derived from the HODO
   equations (:func:`mascot.symbolic.hodo.observer_matrix`) and the Lyapunov
   equation (15) (:mod:`.observer_lyapunov`); identical blocks are solved once;
3. the printed κ of (77) term by term and condition C1, and the rigorous rate
   that actually follows from V of (68) (:mod:`.theorem1`);
4. the design's ``[claims]`` that a check can compute (:mod:`.claims`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mascot.design.resolved import Design
from mascot.symbolic.hodo import observer_matrix
from mascot.design.claims import KNOWN_CLAIMS, Claim, compare_claim
from mascot.symbolic.lyapunov_weights import lyapunov_weights
from .digraph import DigraphLemma, DigraphRate, check_digraph, digraph_rate
from .lemma4 import Lemma4Result, check_lemma4, pd_bound
from .observer_lyapunov import ObserverCheck, check_observer
from .proof_gaps import perturbations, unbounded_terms
from .m_constant import ultimate_bounds
from .theorem1 import Condition, Term, c1_condition, kappa, printed_terms, rigorous_terms

__all__ = ["ObserverEntry", "CheckReport", "check_design", "group_terms", "agent_list", "VERDICTS"]

#: The four verdicts, used by every command (docs/check.md, "Verdicts"):
#: ``certified``: the rigorous rate is positive, no term of V̇ is left unbounded
#: (:mod:`.proof_gaps`), and an invariant sublevel set of V holds the design's initial
#: states (:mod:`.region`): the trajectories stay in it and end within its ultimate bound;
#: ``rate-only``: the rate is positive and nothing is unbounded, but no such region was
#: established (the rate is sound where the bounds of M hold, and nothing says the
#: trajectories stay there);
#: ``printed-only``: the paper's printed inequality holds but the sound one does not;
#: ``not feasible``: none of these.
VERDICTS = ("certified", "rate-only", "printed-only", "not feasible")

_PAIR = {"k": "consensus"}


@dataclass(frozen=True)
class ObserverEntry:
    """The observer check of one agent and subsystem."""

    agent: int
    subsystem: int
    check: ObserverCheck


@dataclass(frozen=True)
class CheckReport:
    """Everything `mascot check` computed for one design.

    Attributes
    ----------
    feasible : bool
        Every condition holds, every K_i^q is Hurwitz with P_i^q ≻ 0, L(L̃) ≻ 0, the
        identity (20) is verified and the printed κ > 0.
    kappa, kappa_rigorous : float or None
        The printed κ of (77) and the rate that follows from V (68); None where a
        term is undefined (no P for a non-Hurwitz K).
    """

    design: str
    source: str
    feasible: bool
    feasible_rigorous: bool
    kappa: float | None
    kappa_rigorous: float | None
    binding: Term | None
    binding_rigorous: Term | None
    lemma4: Lemma4Result | None
    """Lemma 4 of an undirected (symmetric) graph; None for a digraph (see ``digraph``)."""
    conditions: list[Condition]
    terms: list[Term]
    terms_rigorous: list[Term]
    observers: list[ObserverEntry]
    claims: list[Claim]
    bounds: Any = None
    bounds_rigorous: Any = None
    reasons: list[str] = field(default_factory=list)
    topologies: list[dict[str, Any]] = field(default_factory=list)
    unbounded_terms: list[str] = field(default_factory=list)
    region: Any = None
    """The :class:`~.region.RegionCertificate` (None when not computed: ``check_design(region=False)``)."""
    digraph: DigraphLemma | None = None
    """The M-matrix lemma of a directed, non-symmetric graph (:mod:`.digraph`); None otherwise."""
    digraph_rate: DigraphRate | None = None
    """The rate of the digraph's weighted V (its comparison matrix, weights and q = 1 terms of M)."""
    switching: Any = None
    """The :class:`~.switching.SwitchingCertificate` of a design whose faults only switch its graph."""
    dwell: Any = None
    """The :class:`~.dwell.DwellCertificate` of such a design: every schedule of its graphs with a dwell time."""

    @property
    def rate_sound(self) -> bool:
        """The rigorous rate is positive and nothing in V̇ is unbounded (the first two conditions of certified)."""
        M = None if self.bounds_rigorous is None else self.bounds_rigorous.M
        return bool(self.feasible_rigorous and not self.unbounded_terms and (M is None or math.isfinite(M)))

    @property
    def certified(self) -> bool:
        """:attr:`rate_sound`, and an invariant region holds the initial states (:mod:`.region`)."""
        return bool(self.rate_sound and self.region is not None and self.region.certified)

    @property
    def verdict(self) -> str:
        """One of :data:`VERDICTS`."""
        if self.certified:
            return "certified"
        if self.rate_sound:
            return "rate-only"
        return "printed-only" if self.feasible else "not feasible"

    def to_json(self) -> dict[str, Any]:
        """The documented ``mascot check --json`` object."""
        lem = self.lemma4
        lemma = None if lem is None else {
            "positive_definite": bool(lem.positive_definite),
            "lambda_min": _num(lem.lambda_min),
            "lambda_max": _num(lem.lambda_max),
            "lambda_max_delta": _num(lem.lambda_max_delta),
            "identity_verified": bool(lem.identity_verified),
            "identity_residual": _num(lem.identity_residual),
            "components": int(lem.components),
        }
        return {
            "design": self.design,
            "source": self.source,
            "verdict": self.verdict,
            "certified": self.certified,
            "feasible": self.feasible,
            "feasible_rigorous": self.feasible_rigorous,
            "kappa": _num(self.kappa),
            "kappa_rigorous": _num(self.kappa_rigorous),
            "binding": _term(self.binding),
            "binding_rigorous": _term(self.binding_rigorous),
            "reasons": list(self.reasons),
            "lemma4": lemma,
            "digraph": None if self.digraph is None else {
                **self.digraph.to_json(),
                "weights": [_num(v) for v in self.digraph.weights],
                "kappa_before_signals": None if self.digraph_rate is None else _num(self.digraph_rate.kappa0),
            },
            "conditions": [
                {"name": c.name, "agent": c.agent, "lhs": _num(c.lhs), "rhs": _num(c.rhs), "holds": bool(c.holds)}
                for c in self.conditions
            ],
            "kappa_terms": [_term(t) for t in self.terms],
            "kappa_terms_rigorous": [_term(t) for t in self.terms_rigorous],
            "observers": [
                {
                    "agent": o.agent,
                    "subsystem": o.subsystem,
                    "hurwitz": bool(o.check.hurwitz),
                    "max_real_eig": _num(o.check.max_real_eig),
                    "P_min_eig": _num(o.check.P_min_eig),
                    "P_max_eig": _num(o.check.P_max_eig),
                    "residual": _num(o.check.residual),
                    "backend_difference": _num(o.check.backend_difference),
                }
                for o in self.observers
            ],
            "claims": [
                {"name": c.name, "claimed": c.claimed, "computed": _num(c.computed), "agrees": bool(c.agrees)}
                for c in self.claims
            ],
            "bounds": _bounds(self.bounds),
            "bounds_rigorous": _bounds(self.bounds_rigorous),
            "topologies": [dict(t) for t in self.topologies],
            "unbounded_terms": list(self.unbounded_terms),
            "region": None if self.region is None else self.region.to_json(),
            "switching": None if self.switching is None else self.switching.to_json(),
            "dwell": None if self.dwell is None else self.dwell.to_json(),
        }


def _g(x: float, digits: int = 6) -> str:
    """A number for a sentence: ``digits`` significant digits, a real minus sign."""
    return f"{x:.{digits}g}".replace("-", "\u2212")


def _num(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _term(t: Term | None) -> dict[str, Any] | None:
    if t is None:
        return None
    return {"term": t.term, "agent": t.agent, "subsystem": t.subsystem, "value": _num(t.value), "formula": t.formula}


def _bounds(b: Any) -> dict[str, Any] | None:
    if b is None:
        return None
    out: dict[str, Any] = {}
    for name, value in vars(b).items():
        if isinstance(value, dict):
            out[name] = [{"agent": k[0], "subsystem": k[1], "value": _num(v)} for k, v in value.items()]
        elif isinstance(value, bool):
            out[name] = value
        else:
            out[name] = _num(value)
    return out


def _key(*arrays: np.ndarray) -> tuple:
    return tuple((a.shape, a.tobytes()) for a in arrays)


def check_design(design: Design, *, region: bool = True, progress=None) -> CheckReport:
    """Check a design against Lemma 4 and Theorem 1, and certify a region where the rate is sound.

    Parameters
    ----------
    design : Design
    region : bool
        Also compute the region certificate (:mod:`.region`) when the rigorous rate is
        positive and nothing is unbounded; without it the verdict is at best ``rate-only``.
    progress : callable(str), optional
        Told what the region certificate is doing (it can take seconds).

    Returns
    -------
    CheckReport
    """
    m = design.system.dim
    reasons: list[str] = []
    directed = design.graph.one_way
    dl = None
    if directed:  # the M-matrix lemma replaces Lemma 4 (docs/check.md §1b); (77) is not defined
        given = design.agents[0].analysis.graph_weight is not None  # [analysis] graph_weight, else L̃⁻ᵀ1
        dl = check_digraph(design.graph.adjacency, design.graph.pinning, p=lyapunov_weights(design).p if given else None)
        lem = None
        lmd = None
        if not dl.holds:
            reasons.append("L + H is not a nonsingular M-matrix with Q = PL̃ + L̃ᵀP ≻ 0 (the digraph lemma fails)")
        reasons.append("the graph is directed: Theorem 1 as printed (Lemma 4, λ_max(Δ) of a symmetric L + H) "
                       "defines no κ; the rigorous rate is that of the weighted V (§4f)")
    else:
        lem = check_lemma4(design.graph.adjacency, design.graph.pinning, m)
        lmd = lem.lambda_max_delta
        if not lem.positive_definite and lem.lambda_min > 0:  # computed positive, inside the rounding bound
            bound = pd_bound(lem.L_tilde.shape[0], lem.lambda_max)
            reasons.append(f"L(L̃) = (L + H) ⊗ I_m cannot be certified positive definite: its computed λ_min = "
                           f"{_g(lem.lambda_min, 3)} is below the rounding bound 8Nε λ_max = {_g(bound, 3)} "
                           "(the graph's weights span too many decades for double precision)")
        elif not lem.positive_definite:
            reasons.append("L(L̃) = (L + H) ⊗ I_m is not positive definite (Lemma 4 fails)")
        if lem.positive_definite and not lem.identity_verified:
            reasons.append(f"identity (20) not verified (residual {_g(lem.identity_residual, 3)})")

    cache: dict[tuple, tuple[np.ndarray, ObserverCheck]] = {}
    observers: list[ObserverEntry] = []
    conditions: list[Condition] = []
    terms: list[Term] = []
    terms_rig: list[Term] = []
    undefined = False
    P_all: dict[tuple[int, int], np.ndarray] = {}
    perturbed = perturbations(design)  # item 6 of theorem1: the signals V̇ keeps, bounded by Young
    for agent in design.agents:
        P: dict[int, np.ndarray] = {}
        if agent.observer is not None:
            for q in agent.observer.subsystems:
                gains = agent.observer.gains[q]
                Q = agent.analysis.Q[q]
                key = _key(*gains, Q)
                if key not in cache:
                    K = observer_matrix(gains)
                    cache[key] = (K, check_observer(K, Q))
                _, chk = cache[key]
                observers.append(ObserverEntry(agent.index, q, chk))
                if chk.P is not None and chk.positive_definite:
                    P[q] = chk.P
                    P_all[(agent.index, q)] = chk.P
                else:
                    undefined = True
                    why = "is not Hurwitz" if not chk.hurwitz else "has no positive definite P"
                    reasons.append(f"K_{agent.index}^{q} {why} (max Re λ = {_g(chk.max_real_eig)})")
        if lmd is not None:
            conditions.append(c1_condition(agent, lmd))
        if len(P) == (len(agent.observer.subsystems) if agent.observer else 0) and not directed:
            terms.extend(printed_terms(agent, P))
            if lmd is not None:
                terms_rig.extend(rigorous_terms(agent, P, lmd,
                                                perturbed={p.subsystem for p in perturbed.get(agent.index, ())}))
    failing: dict[tuple[str, str, str], list[int]] = {}
    for c in conditions:
        if not c.holds:
            failing.setdefault((c.name, _g(c.lhs), _g(c.rhs)), []).append(c.agent)
    for (name, lhs, rhs), agents in failing.items():
        who = f"agent {agents[0]}" if len(agents) == 1 else f"agents {agent_list(agents)}"
        reasons.append(f"{name} fails for {who}: {lhs} < {rhs}")

    rate = None
    if directed and dl.holds and not undefined:
        rate = digraph_rate(design, P_all, perturbed)
        terms_rig = list(rate.terms)
    kap, bind = kappa(terms) if terms and not undefined else (None, None)
    kap_r, bind_r = kappa(terms_rig) if terms_rig and not undefined and (lmd is not None or rate) else (None, None)
    if kap is not None and not kap > 0:
        reasons.append(f"κ = {_g(kap)} ≤ 0, set by the {bind.term} term of agent {bind.agent}"
                       + (f", subsystem {bind.subsystem}" if bind.subsystem else ""))
        worst: dict[str, Term] = {}
        for t in terms:
            if t.value <= 0 and (t.term not in worst or t.value < worst[t.term].value):
                worst[t.term] = t
        if len(worst) > 1:
            reasons.append("terms ≤ 0: " + ", ".join(f"{t.term} ({_g(t.value)}, agent {t.agent})" for t in worst.values()))
    base_ok = (dl.holds if directed else lem.positive_definite and lem.identity_verified) and not undefined
    # C1 gates the printed κ only: it is what replaces the consensus rate by k there; the rigorous
    # rate has the consensus rate itself in its minimum (theorem1 item 3), so C1 adds nothing to it
    feasible = bool(base_ok and all(c.holds for c in conditions) and kap is not None and kap > 0)
    feasible_rig = bool(base_ok and kap_r is not None and kap_r > 0)

    bounds = bounds_rig = None
    if directed and rate is not None and kap_r is not None and kap_r > 0:
        ev = np.linalg.eigvalsh(rate.weights.consensus)  # the E part of V: ½EᵀL̃ᵀPL̃E
        bounds_rig = ultimate_bounds(design.agents, P_all, kap_r, float(ev[0]), float(ev[-1]), rigorous=True,
                                     perturbations=perturbed, digraph=rate)
    elif not directed and lem.positive_definite and not undefined:
        if kap is not None and kap > 0:
            bounds = ultimate_bounds(design.agents, P_all, kap, lem.lambda_min, lem.lambda_max, rigorous=False)
        if kap_r is not None and kap_r > 0:
            bounds_rig = ultimate_bounds(design.agents, P_all, kap_r, lem.lambda_min, lem.lambda_max, rigorous=True,
                                         perturbations=perturbed)

    claims = _claims(design, lem, conditions, kap)
    gaps = unbounded_terms(design)
    if gaps and feasible_rig:
        reasons += [f"not certified: {g}" for g in gaps]
    topologies = _topologies(design, lem, dl)
    for t in topologies[1:]:
        if not t["positive_definite"]:
            end = "the end" if t["end"] is None else f"t = {_g(t['end'])} s"
            reasons.append(f"under the faults, L(L̃) is not positive definite from t = {_g(t['start'])} s to {end} "
                           "(Lemma 4 fails there; Theorem 1 assumes a fixed graph)")
    report = CheckReport(
        design=design.name,
        source=design.source,
        feasible=feasible,
        feasible_rigorous=feasible_rig,
        kappa=kap,
        kappa_rigorous=kap_r,
        binding=bind,
        binding_rigorous=bind_r,
        lemma4=lem,
        conditions=conditions,
        terms=terms,
        terms_rigorous=terms_rig,
        observers=observers,
        claims=claims,
        bounds=bounds,
        bounds_rigorous=bounds_rig,
        reasons=reasons,
        topologies=topologies,
        unbounded_terms=gaps,
        digraph=dl,
        digraph_rate=rate,
    )
    if region and report.rate_sound:
        from dataclasses import replace

        from .region import RegionCertificate, region_certificate
        from .switching import is_switching, switching_certificate

        if is_switching(design):  # a schedule of graphs: docs/check.md §5b
            sw = switching_certificate(design, check=check_design, progress=progress)
            from .region import leader_amplitude

            cert = RegionCertificate(sw.certified, sw.reason, sw.kappa, sw.V0, sw.p, sw.p_final,
                                     tracking_bound=sw.tracking_bound_final,
                                     consensus_bound=sw.consensus_bound_final, amplitude=leader_amplitude(design),
                                     tracking={a.variant for a in design.agents} == {"tracking"},
                                     notes=(f"switching: {len(sw.modes)} graphs, μ = {sw.mu:.4g}, κ = {sw.kappa:.4g}, "
                                            f"τ_a = {sw.tau_a:.4g} s, N₀ = {sw.N0}; while switching "
                                            f"|y_i − y^d| ≤ {max(sw.tracking_bound):.4g}",) if sw.certified else ())
            from .dwell import dwell_certificate

            dw = dwell_certificate(design, check=check_design, switching=sw, progress=progress)  # §5c
            report = replace(report, switching=sw, dwell=dw)
        else:
            cert = region_certificate(design, report, progress=progress)
        if not cert.certified:
            reasons.append(f"rate only, not certified: {cert.reason}")
        report = replace(report, region=cert)
    return report


def _topologies(design: Design, nominal: Lemma4Result | None, digraph: DigraphLemma | None) -> list[dict[str, Any]]:
    """Lemma 4 (a digraph: the M-matrix lemma) for every graph the design's faults produce, the fault-free one first.

    ``feasible`` describes the fault-free graph only: Theorem 1 assumes a fixed graph.
    For a digraph ``positive_definite`` says the digraph lemma holds and ``lambda_min`` is λ_min(Q).
    """
    from mascot.design.faults import topology_phases

    horizon = max([design.simulation.t_final, *(f.start for f in design.faults)])
    out = []

    def row(lem) -> tuple[bool, float | None, float | None]:
        if isinstance(lem, DigraphLemma):
            return lem.holds, lem.q_min, None
        return lem.positive_definite, lem.lambda_min, lem.lambda_max_delta

    first = nominal if nominal is not None else digraph
    cache: dict[bytes, Any] = {first.L_tilde.tobytes(): first}
    for phase in topology_phases(design.graph.adjacency, design.graph.pinning, design.faults, horizon):
        A, h = phase.adjacency, phase.pinning
        key = (np.diag(A.sum(axis=1)) - A + np.diag(h)).tobytes()
        if key not in cache:
            cache[key] = (check_digraph(A, h) if digraph is not None
                          else check_lemma4(A, h, design.system.dim))
        pd, lam, lmd = row(cache[key])
        end = None if phase.end >= horizon and any(f.end == float("inf") for f in design.faults) else phase.end
        out.append({"start": phase.start, "end": end, "positive_definite": bool(pd),
                    "lambda_min": _num(lam), "lambda_max_delta": _num(lmd)})
    return out


def _claims(design: Design, lem: Lemma4Result | None, conditions: list[Condition], kap: float | None) -> list[Claim]:
    computed: dict[str, Any] = {
        "lambda_max_delta": None if lem is None else lem.lambda_max_delta,
        "C1_holds": bool(conditions) and all(c.holds for c in conditions),
        "kappa_positive": kap is not None and kap > 0,
    }
    out = []
    for name, claimed in design.claims.items():
        if KNOWN_CLAIMS[name].computed_by != "check":
            continue
        value = computed[name]
        if value is None:
            value = float("nan")
        out.append(compare_claim(name, claimed, value))
    return out


def group_terms(terms: list[Term], rigorous: list[Term]) -> list[tuple[Term, list[int], Term | None]]:
    """Pair each printed term with its rigorous counterpart and merge agents with equal values.

    The printed ``k`` pairs with the rigorous ``consensus`` rate. Rows are merged when
    the term, subsystem, printed and rigorous values agree to 12 significant digits.
    """
    rig = {(_PAIR.get(x.term, x.term), x.agent, x.subsystem if x.term != "consensus" else None): x for x in rigorous}
    rows: dict[tuple, tuple[Term, list[int], Term | None]] = {}
    for term in terms:
        other = rig.get((_PAIR.get(term.term, term.term), term.agent, term.subsystem))
        key = (term.term, term.subsystem, f"{term.value:.12g}", None if other is None else f"{other.value:.12g}")
        if key in rows:
            rows[key][1].append(term.agent)
        else:
            rows[key] = (term, [term.agent], other)
    return list(rows.values())


def agent_list(agents: list[int]) -> str:
    """Agent numbers for a table cell: a consecutive run as ``1–4``, else ``1, 3``."""
    if len(agents) > 2 and agents == list(range(agents[0], agents[-1] + 1)):
        return f"{agents[0]}–{agents[-1]}"
    return ", ".join(map(str, agents))
