"""The whole synthesis in one call: gains, then the proof's constants, then (rigorous) a region.

:func:`synthesize` is what ``mascot synth`` and the report's synthesis section run:

1. with ``gains``: the smallest gain changes within the caps that reach the target rate
   (:func:`.gains.synth_gains`), applied to the design file's text and reloaded, so the
   design carried on is exactly what a written file would load as;
2. the constants P, a, b, π (:func:`.constants.synth_constants`), or the certificate that
   none exist;
3. with ``rigorous`` and a sound rate: the filter weight ρ_B (and with ``gains`` shorter
   filters) for an invariant region holding the initial states (:func:`.region.synth_region`),
   from synth's constants and from the design's own, keeping the certified one with the
   smaller ultimate bound.

:meth:`Synthesis.document` is the edited design file (a tomlkit document), ready to be
written; the caller (the CLI) adds its header and writes it.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mascot.design.resolved import Design
from mascot.design.writer import Edit, apply_edits, per_q, source_document, toml_gain

__all__ = ["Synthesis", "synthesize", "constant_edits", "region_edits"]


@dataclass(frozen=True, eq=False)
class Synthesis:
    """What :func:`synthesize` found.

    Attributes
    ----------
    source : Design
        The design synthesised for.
    design : Design
        The final design: gains, constants and (rigorous) filter weight applied.
    gains : GainsResult or None
        The gain search (``gains=True``).
    constants : ConstantsResult or None
        None when the gain search found no gains within the caps.
    region : RegionSynthesis or None
        The region search (``rigorous`` with a sound rate).
    changes : list of GainChange
        Every gain changed (the gain search's and the region's shorter filters).
    constants_used : str
        ``"synth"`` (the constants step 2 found) or ``"design"`` (the design's own gave the smaller region).
    """

    source: Design
    design: Design
    gains: Any
    constants: Any
    region: Any
    changes: list = field(default_factory=list)
    constants_used: str = "synth"
    _edits: tuple = ()
    digraph: Any = None
    """The :class:`~.digraph.DigraphSynthesis` of a directed, non-symmetric graph (None otherwise)."""
    dwell: Any = None
    """The :class:`~.dwell.DwellSynthesis` of ``dwell=τ_d`` (None otherwise)."""

    @property
    def found(self) -> bool:
        """Constants that make the rate asked for positive and, rigorous, a region (with ``dwell``: the dwell-time
        certificate for every schedule of the design's graphs, docs/check.md §5c): what exit 0 means."""
        ok = self.constants is not None and self.constants.feasible
        if self.dwell is not None:
            return bool(ok and self.dwell.certified)
        return bool(ok and (self.region is None or self.region.certified))

    def document(self):
        """The source design file's document with every edit of the synthesis applied."""
        _, doc = source_document(self.source)
        return apply_edits(doc, list(self._edits))


def constant_edits(design: Design) -> list[Edit]:
    """[analysis] Q (per observer q), a, b, pi (one number or a list of n), and filter_weight where it is not 1."""
    n = design.system.order
    edits = []
    for key in ("a", "b", "pi"):
        vals = {ag.index: [float(getattr(ag.analysis, key)[q]) for q in range(1, n + 1)] for ag in design.agents}
        edits.append(Edit("analysis", key, {i: v[0] if len(set(v)) == 1 else v for i, v in vals.items()}))
    Q = {ag.index: per_q({q: toml_gain(ag.analysis.Q[q]) for q in sorted(ag.analysis.Q)})
         for ag in design.agents if ag.analysis.Q}
    if Q:
        edits.append(Edit("analysis", "Q", Q))
    weights = {ag.index: [float(ag.analysis.filter_weight.get(q, 1.0)) for q in range(1, n)] for ag in design.agents}
    if any(v != 1.0 for vals in weights.values() for v in vals):  # ρ_B of (75), docs/check.md §4e
        edits.append(Edit("analysis", "filter_weight", {i: v[0] if len(set(v)) == 1 else v for i, v in weights.items()}))
    return edits


def region_edits(original: Design, design: Design) -> list[Edit]:
    """``controller.filter_time_constants`` where the region synthesis shortened Υ."""
    changed = {ag.index: [toml_gain(u) for u in ag.Upsilon] for ag, old in zip(design.agents, original.agents)
               if any(not np.array_equal(np.asarray(u), np.asarray(v)) for u, v in zip(ag.Upsilon, old.Upsilon))}
    return [Edit("controller", "filter_time_constants", changed)] if changed else []


def _with_design(r, design: Design):
    """The constants result with the design the region synthesis edited (its rates re-evaluated by check)."""
    from mascot.verify.check import check_design

    rep = check_design(design, region=False)
    return replace(r, design=design, kappa=rep.kappa, kappa_rigorous=rep.kappa_rigorous, binding=rep.binding,
                   binding_rigorous=rep.binding_rigorous, terms=rep.terms, terms_rigorous=rep.terms_rigorous)


def _upsilon_changes(before: Design, after: Design) -> list:
    """The Υ the region synthesis shortened, as gain changes (for the header and the summary)."""
    from .edits import GainChange

    out = [([toml_gain(u) for u in a.Upsilon], [toml_gain(u) for u in b.Upsilon], a.index)
           for a, b in zip(before.agents, after.agents)]
    out = [o for o in out if o[0] != o[1]]
    if not out:
        return []
    return [GainChange(tuple(i for *_, i in out), "controller.filter_time_constants", out[0][0], out[0][1],
                       "a faster DSC filter admits the filter weight ρ_B the region needs (docs/check.md §4e)")]


def synthesize(design: Design, *, gains: bool = False, rigorous: bool = False, target: float | None = None,
               a_max: float | None = None, pi_max: float | None = None, solver: str = "clarabel",
               dwell: float | None = None, progress: Callable[[str], None] | None = None) -> Synthesis:
    """Gains (``gains``), constants and (``rigorous``) a region for ``design``; see the module notes.

    Parameters
    ----------
    design : Design
    gains : bool
        Search gains too (``mascot synth --gains``).
    rigorous : bool
        The rigorous rate, then a region holding the initial states (``--rigorous``).
    target : float, optional
        The rate the gain search aims at (default: min k_i within the caps).
    a_max, pi_max : float, optional
        Caps (default :data:`.constants.A_MAX`, :data:`.constants.PI_MAX`).
    solver : {"clarabel", "scs"}
    dwell : float, optional
        A dwell time τ_d (s): after the rest, the gains C^q that certify every schedule of the design's graphs
        with switches at least τ_d apart (:func:`.dwell.synth_dwell`); needs ``rigorous`` and a graph schedule.
    progress : callable(str), optional
        Told each phase.

    Returns
    -------
    Synthesis
    """
    if dwell is not None:
        return _synthesize_dwell(design, dwell, gains=gains, rigorous=rigorous, target=target, a_max=a_max,
                                 pi_max=pi_max, solver=solver, progress=progress)
    from mascot.design.loader import loads_design
    from mascot.design.writer import dumps

    from .constants import A_MAX, PI_MAX, synth_constants

    say = progress or (lambda text: None)
    a_max = A_MAX if a_max is None else a_max
    pi_max = PI_MAX if pi_max is None else pi_max
    if design.graph.one_way:
        return _synthesize_digraph(design, gains=gains, rigorous=rigorous, a_max=a_max, pi_max=pi_max,
                                   solver=solver, progress=progress)
    current, changes, edits, g = design, [], [], None
    if gains:
        from .gains import synth_gains

        say(f"searching gains for the {'rigorous rate' if rigorous else 'printed κ'} (pole placements, leakage, Γ)")
        g = synth_gains(design, target=target, a_max=a_max, pi_max=pi_max, solver=solver, rigorous=rigorous)
        changes = list(g.changes)
        if not g.reachable:
            return Synthesis(design, design, g, None, None, changes)
        edits = list(g.edits)
        _, doc = source_document(design)
        current = loads_design(dumps(apply_edits(doc, edits)), source=f"{design.source} (gains edited)")
    say("the proof's constants P, a, b, π (one SDP per distinct block)")
    r = synth_constants(current, a_max=a_max, pi_max=pi_max, rigorous=rigorous, solver=solver)
    region, used = None, "synth"
    if rigorous and r.feasible:  # the rate is sound: now a region holding the initial states
        from mascot.verify.check import check_design

        from .region import synth_region

        # from the constants synth found, and from the design's own when they give a sound rate too (the
        # rate-maximising constants need not give the smallest region): the certified one with the smaller bound
        starts = [r.design] + ([current] if check_design(current, region=False).rate_sound else [])
        tries = [(start, synth_region(start, gains=gains, check=check_design, progress=progress)) for start in starts]
        good = [(st, rg) for st, rg in tries if rg.certified]
        before, region = min(good, key=lambda t: max(t[1].certificate.tracking_bound)) if good else tries[0]
        used = "synth" if before is r.design else "design"
        if region.certified:
            r = _with_design(r, region.design)
            changes = changes + _upsilon_changes(before, region.design)
    final = r.design
    if r.feasible:
        edits = edits + constant_edits(final) + (region_edits(current, final) if region is not None else [])
    return Synthesis(design, final, g, r, region, changes, used, tuple(edits))


def _synthesize_digraph(design: Design, *, gains: bool, rigorous: bool, a_max: float, pi_max: float, solver: str,
                        progress: Callable[[str], None] | None) -> Synthesis:
    """A directed graph: P and ρ_B by :func:`.digraph.synth_digraph`, the design's own Q, a, b, π and gains."""
    from mascot.kernel.errors import DesignError
    from mascot.verify.check import check_design

    from .constants import ConstantsResult
    from .digraph import synth_digraph
    from .region import RegionSynthesis

    if gains:
        raise DesignError("the gain search does not cover a directed, non-symmetric graph yet; `mascot synth "
                          "--rigorous` searches its weights P and the filter weight ρ_B", key="--gains")
    if not rigorous:
        raise DesignError("a directed, non-symmetric graph has no printed κ of (77) to synthesise for; use "
                          "--rigorous (the rate of the weighted V, docs/check.md §4f)", key="--rigorous")
    found = synth_digraph(design, solver=solver, progress=progress, check=check_design)
    rep = found.report
    r = ConstantsResult(design=found.design, objective="rigorous", minimised="kappa", feasible=rep.rate_sound,
                        kappa=None, kappa_rigorous=rep.kappa_rigorous, binding=None,
                        binding_rigorous=rep.binding_rigorous, terms=[], terms_rigorous=list(rep.terms_rigorous),
                        conditions=[], bound=None, constants=(), certificate=None,
                        solver=f"{solver} (the weights P; Q, a, b, π are the design's)", a_max=a_max, pi_max=pi_max,
                        distinct_blocks=0, solves=0)
    region = RegionSynthesis(found.design, rep.region, None if math.isnan(found.filter_weight) else found.filter_weight,
                             1.0, found.reason) if rep.rate_sound else None
    edits = [Edit("analysis", "graph_weight", {a.index: float(p) for a, p in zip(design.agents, found.p)},
                  f"p_i of the weighted V, {found.p_source} (docs/check.md §4f)")]
    if not math.isnan(found.filter_weight):
        edits.append(Edit("analysis", "filter_weight", {a.index: found.filter_weight for a in design.agents},
                          "ρ_B of (75), docs/check.md §4e"))
    return Synthesis(design, found.design, None, r, region, [], "digraph", tuple(edits), found)


def _synthesize_dwell(design: Design, tau: float, *, rigorous: bool, progress: Callable[[str], None] | None,
                      **kw) -> Synthesis:
    """The synthesis without ``dwell``, then the gains for the dwell time (:func:`.dwell.synth_dwell`)."""
    from mascot.kernel.errors import DesignError
    from mascot.verify.check import check_design
    from mascot.verify.switching import is_switching

    from .dwell import synth_dwell

    if not rigorous:
        raise DesignError("a dwell-time certificate is built on the rigorous rate; use --rigorous", key="--dwell")
    if not is_switching(design):
        raise DesignError("the design has no schedule of graphs to switch among (faults that only switch the "
                          "graph: link-loss, link-weight, leader-loss, dropout 'vanish'; or [[topologies]] with "
                          "[switching])", key="--dwell")
    syn = synthesize(design, rigorous=True, progress=progress, **kw)
    if syn.constants is None or not syn.constants.feasible:
        return syn
    found = synth_dwell(syn.design, tau, check=check_design, progress=progress)
    if not found.certified:
        return replace(syn, dwell=found)
    if found.scale == 1.0:
        return replace(syn, dwell=found)
    from .region import RegionSynthesis

    r = _with_design(syn.constants, found.design)  # the new gains' rates, and their region for the design's schedule
    rep = check_design(found.design)
    old = syn.region
    region = RegionSynthesis(found.design, rep.region, None if old is None else old.filter_weight,
                             1.0 if old is None else old.upsilon_scale,
                             "" if rep.certified else (rep.region.reason if rep.region is not None else ""))
    return replace(syn, design=found.design, constants=r, region=region, dwell=found,
                   _edits=syn._edits + tuple(found.edits(design)))
