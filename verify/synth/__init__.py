"""Synthesis (``mascot synth``): the proof's constants and the smallest gain changes.

- :mod:`.blocks`: one observer/network block of the proof and its level (an LMI per block).
- :mod:`.design_blocks`: from a design to its distinct blocks, and the constants back into it.
- :mod:`.constants`: Q, a, b, π maximising κ (or minimising the ultimate bound).
- :mod:`.certificate`: the checkable certificate that no constants exist.
- :mod:`.poles`: observer poles -> the gains and the matrix K of (14).
- :mod:`.gains`: the smallest gain changes (log-ratio norm, within caps) reaching a target κ.
- :mod:`.edits`: those changes as design-file edits.
- :mod:`.region`: the filter weight (and filters) for an invariant region holding the initial states.
- :mod:`.pipeline`: the whole synthesis in one call (:func:`~.pipeline.synthesize`, what ``mascot synth`` runs).
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "A_MAX": ".constants", "PI_MAX": ".constants", "BlockConstants": ".constants",
    "ConstantsResult": ".constants", "GraphSpectrum": ".constants", "graph_spectrum": ".constants",
    "synth_constants": ".constants", "apply_constants": ".constants",
    "Certificate": ".certificate", "certify": ".certificate", "ARGUMENT": ".certificate",
    "GainCaps": ".gains", "GainsResult": ".gains", "synth_gains": ".gains",
    "GainChange": ".edits", "build_edits": ".edits",
    "Block": ".blocks", "Choice": ".blocks", "BlockSolver": ".blocks",
    "coefficients": ".poles", "observer_block": ".poles",
    "RegionSynthesis": ".region", "synth_region": ".region", "best_filter_weight": ".region",
    "Synthesis": ".pipeline", "synthesize": ".pipeline", "constant_edits": ".pipeline", "region_edits": ".pipeline",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
