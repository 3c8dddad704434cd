r"""Audit of Theorem 1's inequality V̇ ≤ −κV + M (77) along a simulated trajectory.

:func:`audit` evaluates V of (68), its components and V̇ (from
:func:`mascot.symbolic.lyapunov.lyapunov_terms`) on every sample with ``Function.map`` (compiled C
for long runs, :func:`.compiled.function_cache.mapped`)
(:func:`run_audit`: on every k-th sample of a run beyond :data:`AUDIT_WORK`), and
:func:`audit_values` (pure numpy, also usable on its own) compares V̇ with the bound
−κV + M for each κ given (the printed κ of (77) and the rigorous rate of
:mod:`mascot.verify.theorem1`). Per κ it reports the samples where V̇ exceeds the bound,
their fraction, the time intervals they form (maximal runs of consecutive violating
samples, as (first time, last time)), and

.. math:: M_{required}(\kappa) = \max_k \big(\dot V(t_k) + \kappa V(t_k)\big),

the smallest M for which (77) holds at every sample with that κ. M = None means "unknown"
(the design gives no bounds B̄, β, ‖W*‖): the bound is then computed with M = 0 and a note
says so. A sample where V or V̇ is not finite counts as a violation (nothing is verified).

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (68), (77), (78).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from mascot.symbolic.lyapunov import TERM_NAMES, LyapunovFunctions

from .compiled.function_cache import mapped

__all__ = ["BoundCheck", "LyapunovAudit", "PreparedAudit", "audit", "audit_values", "violation_intervals", "summary",
           "prepare_audit", "run_audit"]


@dataclass(frozen=True, eq=False)
class BoundCheck:
    """V̇ against −κV + M for one κ.

    Attributes
    ----------
    label : str
        ``"printed"`` (κ of (77)) or ``"rigorous"``.
    kappa, M : float
        The κ and the M used (0 when M is unknown).
    M_known : bool
    bound : ndarray (K,)
        −κV + M.
    exceeds : ndarray of bool (K,)
        V̇ > bound + atol, or a non-finite sample.
    fraction : float
        Share of samples in ``exceeds``.
    intervals : tuple of (float, float)
        Maximal runs of violating samples, (first t, last t).
    M_required : float
        max_k (V̇ + κV) over the finite samples (NaN if none).
    """

    label: str
    kappa: float
    M: float
    M_known: bool
    bound: np.ndarray
    exceeds: np.ndarray
    fraction: float
    intervals: tuple[tuple[float, float], ...]
    M_required: float

    @property
    def holds(self) -> bool:
        """No sample violates the bound."""
        return not bool(self.exceeds.any())


@dataclass(frozen=True, eq=False)
class LyapunovAudit:
    """V, its components and V̇ on the samples, and one :class:`BoundCheck` per κ given."""

    t: np.ndarray
    V: np.ndarray
    components: dict[str, np.ndarray]
    Vdot: np.ndarray
    M: float | None
    checks: tuple[BoundCheck, ...]
    notes: tuple[str, ...] = field(default=())
    verdict: str | None = None
    """The design's verdict (:data:`mascot.verify.check.VERDICTS`) when the audit knows the design."""
    region: dict | None = None
    """The certified region (``{"p0", "p_final"}``) of a certified design, else None."""
    contradiction: str | None = None
    """For a certified design whose run leaves the certified region {V ≤ p₀}: when, and which part of V."""

    def check(self, label: str) -> BoundCheck | None:
        """The check labelled ``label``, or None."""
        return next((c for c in self.checks if c.label == label), None)


def violation_intervals(t: np.ndarray, mask: np.ndarray) -> tuple[tuple[float, float], ...]:
    """Maximal runs of True in ``mask`` as (t[first], t[last]) pairs."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return ()
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return tuple((float(t[a]), float(t[b])) for a, b in zip(starts, stops))


def _vector(a: object, name: str, K: int | None = None) -> np.ndarray:
    v = np.asarray(a, dtype=float)
    if v.ndim != 1 or (K is not None and v.size != K):
        want = f"({K},)" if K is not None else "1-D"
        raise ValueError(f"{name} must have shape {want}; found {v.shape}")
    return v


def audit_values(t: np.ndarray, V: np.ndarray, Vdot: np.ndarray, kappa: float | None,
                 kappa_rigorous: float | None, M: float | None, *, M_rigorous: float | None = None,
                 components: Mapping[str, np.ndarray] | None = None, atol: float = 0.0) -> LyapunovAudit:
    """Compare sampled V̇ with −κV + M (77); the numeric part of :func:`audit`.

    Parameters
    ----------
    t, V, Vdot : ndarray (K,)
        Sample times (non-decreasing), V and V̇ there.
    kappa, kappa_rigorous : float or None
        The printed and the rigorous κ; None skips that check.
    M : float or None
        M of (77) for the printed κ; None: unknown, 0 is used.
    M_rigorous : float or None
        M for the rigorous rate (the rigorous bounds' M: its network part differs); None:
        unknown, 0 is used. Each κ is checked against its own M, never the other's.
    components : mapping of str to ndarray (K,), optional
        Kept in the result (V_consensus ... V_D).
    atol : float
        A sample violates the bound when V̇ > −κV + M + atol.
    """
    t = _vector(t, "t")
    if t.size == 0 or np.any(np.diff(t) < 0):
        raise ValueError("t must be a non-empty, non-decreasing array of sample times")
    V, Vdot = _vector(V, "V", t.size), _vector(Vdot, "Vdot", t.size)
    comps = {k: _vector(v, k, t.size) for k, v in (components or {}).items()}
    notes = []
    for value in (M, M_rigorous):
        if value is not None and not np.isfinite(value):
            raise ValueError(f"M must be finite or None; found {value!r}")
    finite = np.isfinite(V) & np.isfinite(Vdot)
    if not finite.all():
        notes.append(f"{int((~finite).sum())} samples with non-finite V or V̇ count as violations")
    checks = []
    for label, kap, M_k in (("printed", kappa, M), ("rigorous", kappa_rigorous, M_rigorous)):
        if kap is None:
            continue
        if not kap > 0:
            notes.append(f"the {'printed κ' if label == 'printed' else 'rigorous rate'} {kap:.6g} ≤ 0: (77) then "
                         "claims no decay")
        elif M_k is None:
            notes.append(f"M of the {label} rate is unknown (the design gives no bounds B̄, β, ‖W*‖), so the audit "
                         "takes M = 0: the bound is −κV")
        Mu = 0.0 if M_k is None else float(M_k)
        bound = -kap * V + Mu  # (77)
        with np.errstate(invalid="ignore"):
            exceeds = ~finite | (Vdot > bound + atol)
        s = Vdot[finite] + kap * V[finite]
        checks.append(BoundCheck(label, float(kap), Mu, M_k is not None, bound, exceeds, float(exceeds.mean()),
                                 violation_intervals(t, exceeds), float(s.max()) if s.size else float("nan")))
    return LyapunovAudit(t, V, comps, Vdot, None if M is None else float(M), tuple(checks), tuple(notes))


def audit(lyap: LyapunovFunctions, t: np.ndarray, w: np.ndarray, kappa: float | None,
          kappa_rigorous: float | None, M: float | None, *, M_rigorous: float | None = None,
          atol: float = 0.0, evaluator=None) -> LyapunovAudit:
    """V, its components, V̇ and the check of (77) along a trajectory.

    Parameters
    ----------
    lyap : LyapunovFunctions
        From :func:`mascot.symbolic.lyapunov.lyapunov_terms` for the simulated loop.
    t : ndarray (K,)
    w : ndarray (K, size)
        The closed-loop state at the times t (``SimulationResult.t``, ``.w``).
    kappa, kappa_rigorous, M, M_rigorous, atol
        As in :func:`audit_values` (e.g. ``check_design(design).kappa``, ``.kappa_rigorous``,
        ``.bounds.M``, ``.bounds_rigorous.M``).
    evaluator : casadi.Function, optional
        The terms of V and V̇ in one Function of (t, w), built from ``lyap`` before (:func:`prepare_audit`);
        default: built here.
    """
    t = _vector(t, "t")
    w = np.asarray(w, dtype=float)
    if w.shape != (t.size, lyap.size):
        raise ValueError(f"w must have shape ({t.size}, {lyap.size}); found {w.shape}")
    K = t.size
    with np.errstate(all="ignore"):
        fun = _evaluator(lyap) if evaluator is None else evaluator
        *out, Vdot = (np.array(v).ravel() for v in mapped(fun, K)(t[None, :], w.T))
    comps = dict(zip(TERM_NAMES[:-1], out[:-1]))
    return audit_values(t, out[-1], Vdot, kappa, kappa_rigorous, M, M_rigorous=M_rigorous, components=comps,
                        atol=atol)


def _evaluator(lyap: LyapunovFunctions):
    """One SX Function of (t, w) giving the terms of V and V̇, common subexpressions shared.

    V's terms and V̇ are MX Functions; expanded into one SX Function with CasADi's
    ``cse`` (up to :data:`CSE_MAX_STATES` states) they share their subexpressions (the RBF basis, the disturbance estimates),
    and evaluating it on the paper example's 20 001 samples took 0.87 s here against
    2.9 s for the two MX Functions mapped separately (same values to 1e-12 relative).
    """
    import casadi as ca

    t, w = ca.MX.sym("t"), ca.MX.sym("w", lyap.size)
    both = ca.Function("mascot_lyapunov_audit_mx", [t, w], [*lyap.terms(t, w), lyap.Vdot(t, w)]).expand()
    if lyap.size > CSE_MAX_STATES:
        return both
    ts, ws = ca.SX.sym("t"), ca.SX.sym("w", lyap.size)
    return ca.Function("mascot_lyapunov_audit", [ts, ws], both(ts, ws), {"cse": True})


def summary(result: LyapunovAudit) -> dict:
    """The audit as plain JSON: V(0), V(end), and per κ whether (77) held and the M it needs."""
    def f(x: float) -> float | None:
        return float(x) if np.isfinite(x) else None

    return {
        "V_initial": f(result.V[0]),
        "V_final": f(result.V[-1]),
        "components_final": {k: f(v[-1]) for k, v in result.components.items()},
        "M": result.M,
        "checks": [{"kappa_kind": c.label, "kappa": c.kappa, "M_used": c.M, "M_known": c.M_known,
                    "holds": c.holds, "fraction_violated": c.fraction, "intervals": len(c.intervals),
                    "first_violation": c.intervals[0][0] if c.intervals else None,
                    "M_required": f(c.M_required)} for c in result.checks],
        "notes": list(result.notes),
        "verdict": result.verdict,
        "region": result.region,
        "contradiction": result.contradiction,
    }


AUDIT_WORK = 4e6
"""Samples × closed-loop states the audit evaluates at most; beyond, every k-th sample (and
the last) is audited and a note says so. The paper example (144 states, 20 001 samples:
2.9e6) is audited on every sample; a ring of 1000 agents (36 000 states) over 1 s
(1001 samples) on every 10th: there one sample costs about 20 ms of the CasADi virtual
machine."""
CSE_MAX_STATES = 5000
"""Up to this many states the audit Function shares common subexpressions (CasADi ``cse``:
about 2× faster to evaluate, but building it took 21 s for 36 000 states here)."""


def audit_stride(samples: int, states: int, work: float = AUDIT_WORK) -> int:
    """k: every k-th sample is audited (1 when samples × states ≤ ``work``).

    >>> audit_stride(20001, 144), audit_stride(1001, 36000)
    (1, 10)
    """
    return max(1, -(-int(samples * states) // int(work)))


def _ordinal(n: int) -> str:
    """``n`` as an English ordinal.

    >>> [_ordinal(k) for k in (2, 3, 4, 11, 12, 13, 21, 181, 112)]
    ['2nd', '3rd', '4th', '11th', '12th', '13th', '21st', '181st', '112th']
    """
    n = int(n)
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def thin_for_audit(t: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """The samples :func:`run_audit` evaluates (copies when thinned), and (stride, samples of the run)."""
    K = int(np.size(t))
    stride = audit_stride(K, int(np.shape(w)[1]))
    if stride == 1:
        return np.asarray(t, dtype=float), np.asarray(w, dtype=float), (1, K)
    keep = np.unique(np.r_[np.arange(0, K, stride), K - 1])
    return np.asarray(t, dtype=float)[keep], np.asarray(w)[keep].astype(float), (stride, K)


def planned_stride(t_final: float, step: float, output_step: float, states: int) -> int:
    """:func:`audit_stride` of a run planned over ``t_final`` at ``step``, sampled every ``output_step``
    (t = 0 included): the k of ``simulate_c(states_every=k)`` for the run the audit evaluates."""
    from .output_grid import sample_grid

    return audit_stride(sample_grid(t_final, step, output_step)[2] + 1, int(states))


def audited_samples(result) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """The samples :func:`run_audit` evaluates for a run, and (stride, samples of the run).

    Those the run recorded for the audit (``result.audit_samples``: a compiled run that did not
    keep its states, ``simulate_c(states_every=k)``), else :func:`thin_for_audit` of its w.
    """
    if result.audit_samples is not None:
        return result.audit_samples
    return thin_for_audit(result.t, result.w)


@dataclass(frozen=True, eq=False)
class PreparedAudit:
    """What :func:`run_audit` builds before it reads a sample (:func:`prepare_audit`)."""

    design: object
    """The design as the loop runs it (:meth:`~mascot.design.resolved.Design.as_run`)."""
    report: object
    """Its :class:`~mascot.verify.check.CheckReport`."""
    lyap: LyapunovFunctions
    evaluator: object = None
    """V's terms and V̇ in one SX Function of (t, w) (:func:`_evaluator`), or None: not built yet."""

    def complete(self) -> "PreparedAudit":
        """This with its evaluator built."""
        return self if self.evaluator is not None else dataclasses.replace(self, evaluator=_evaluator(self.lyap))


def prepare_audit(design, loop, report=None, *, evaluator: bool = True) -> PreparedAudit:
    """The check, V's Functions and (with ``evaluator``) their evaluator for auditing runs of ``loop``: all of
    :func:`run_audit` that does not need the samples.

    It can be built while the run goes on: for the 1000-agent ring about 13 s (building V and V̇ for 36,000
    states 4.8 s, expanding them to one SX Function 6.0 s, the check 2.7 s), which ``mascot report`` spends
    while the run with the observer ends, after the one without it. ``report``: as :func:`run_audit`'s.
    """
    from mascot.symbolic.lyapunov import lyapunov_terms

    design = design.as_run(loop.variant, observer=loop.observer, network=loop.network)  # the laws simulated
    if report is None:
        from mascot.verify.check import check_design

        report = check_design(design)
    P = {(o.agent, o.subsystem): o.check.P for o in report.observers if o.check.P is not None}
    lyap = lyapunov_terms(design, loop, P=P or None)
    prepared = PreparedAudit(design, report, lyap)
    return prepared.complete() if evaluator else prepared


def run_audit(design, loop, t: np.ndarray, w: np.ndarray, report=None,
              thinned: tuple[int, int] | None = None, prepared: PreparedAudit | None = None) -> LyapunovAudit:
    """Audit a simulated trajectory with the checker's κ (printed, rigorous) and M (when bounded).

    ``report``: the :class:`~mascot.verify.check.CheckReport` of the design as ``loop`` runs it
    (:meth:`~mascot.design.resolved.Design.as_run`: its variant and switches) when the caller has
    it already (default: :func:`~mascot.verify.check.check_design` of that; for the paper example a
    second check in one process takes about 10 ms, its cost is the first import of python-control).
    Runs longer than :data:`AUDIT_WORK` are audited on every k-th sample (:func:`audit_stride`)
    and the last; the notes say how many. ``thinned`` = (k, samples of the run): ``t``, ``w``
    were thinned already (:func:`thin_for_audit`). ``prepared``: :func:`prepare_audit` of ``design`` and
    ``loop``, built before (then ``report`` is not used).
    """
    if thinned is None:
        t, w, thinned = thin_for_audit(t, w)
    stride, K = thinned
    prepared = prepare_audit(design, loop, report) if prepared is None else prepared
    design, report, lyap = prepared.design, prepared.report, prepared.lyap
    M = report.bounds.M if report.bounds is not None else None
    M_rigorous = report.bounds_rigorous.M if report.bounds_rigorous is not None else None  # its own M, (c)
    result = audit(lyap, t, w, report.kappa, report.kappa_rigorous, M, M_rigorous=M_rigorous,
                   evaluator=prepared.evaluator)
    notes = list(result.notes)
    if stride > 1:
        notes.append(f"audited on every {_ordinal(stride)} sample and the last ({t.size} of {K}): the audit's cost grows "
                     f"with samples × states ({loop.size} states)")
    if M is None and M_rigorous is None and loop.size <= CSE_MAX_STATES:
        from .bounded_signals import run_maxima

        need = run_maxima(design, loop, lyap, t, w)
        if need:
            text = ", ".join(f"{k} ≥ {v:.4g} (agent {a})" for k, (v, a) in need.items())
            notes.append(f"M needs [analysis.bounds]; the smallest bounds this run satisfies are {text}. Given as "
                         "[analysis.bounds] (docs/check.md §5), they let the audit check (77) with the M they imply, "
                         "along this run only")
    if M is not None or M_rigorous is not None:  # M holds only where its bounds do (docs/check.md §5)
        from .bounded_signals import check_bounds_along

        along = check_bounds_along(design, loop, lyap, t, w)
        if along.holds:
            notes.append(f"the {along.checked} signals [analysis.bounds] bound stay within them along the run")
        else:
            f = along.first
            notes.append(f"from t = {f['t']:.6g} s the run leaves the set where M holds: {f['key']} bounds a signal "
                         f"of {f['value']:.4g} > {f['bound']:.4g}, so (77) with this M is not guaranteed there")
    region = contradiction = None
    if report.certified:  # invariance: V(t) ≤ max(V(0), M(p₀)/κ) ≤ p₀ on every sample of every run from there
        reg = report.region
        region = {"p0": reg.p0, "p_final": reg.p_final, "tracking_bound": list(reg.tracking_bound),
                  "consensus_bound": list(reg.consensus_bound)}
        contradiction = region_contradiction(design, loop, lyap, t, result.V, w, reg.p0)
        notes.append(f"the run stays in the certified region V ≤ {reg.p0:.4g} (largest V {np.nanmax(result.V):.4g})"
                     if contradiction is None else contradiction)
    return dataclasses.replace(result, verdict=report.verdict, notes=tuple(notes), region=region,
                               contradiction=contradiction)


#: A run's V above p₀ by more than this (relative) contradicts a region certificate; below, integration error.
REGION_TOL = 1e-6


def region_contradiction(design, loop, lyap, t: np.ndarray, V: np.ndarray, w: np.ndarray, p0: float) -> str | None:
    """A sentence when the run leaves {V ≤ p₀} (beyond :data:`REGION_TOL`), naming the time, agent and part of V.

    The part is the entry of the error coordinates ξ (:mod:`mascot.symbolic.error_coordinates`)
    with the largest share of V at the first sample outside: e.g. ε_3¹ component 2.
    """
    outside = ~(np.asarray(V) <= p0 * (1 + REGION_TOL))
    if not outside.any():
        return None
    k = int(np.argmax(outside))
    from mascot.symbolic.error_coordinates import coordinate_names, weight_matrix

    xi = np.asarray(lyap.coordinates(float(t[k]), np.asarray(w[k], dtype=float)), dtype=float).ravel()
    Wm = weight_matrix(design, loop, lyap)
    share = 0.5 * xi * (Wm @ xi)
    j = int(np.nanargmax(np.where(np.isfinite(share), share, np.inf)))
    name = coordinate_names(design, loop)[j]
    return (f"contradiction: the run leaves the certified region V ≤ {p0:.6g} at t = {float(t[k]):.6g} s "
            f"(V = {float(V[k]):.6g}); the largest part of V there is {name}: the region certificate is wrong "
            "for this run (please report it with the design)")
