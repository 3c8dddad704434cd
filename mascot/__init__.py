"""mascot: design and verification of distributed adaptive NN / HODO consensus controllers.

This package is the command line (:mod:`mascot.cli`: one ``*_cmd`` module per command,
its view beside it) and the face of the library: the names below are re-exported from
the layers, each a package of its own, imports pointing only down this order:

    mascot.kernel <- mascot.design <- mascot.symbolic <- mascot.verify <- mascot.codegen
        <- mascot.simulate <- mascot.deploy <- mascot.sweep <- mascot.reports <- mascot (the CLI)

Examples
--------
>>> import mascot
>>> design = mascot.load_design()          # the embedded Section IV example
>>> report = mascot.check_design(design)   # Lemma 4, (15), Theorem 1
>>> report.feasible
False
"""

from mascot.kernel.lazy_exports import lazy_exports
from mascot.kernel.version import __version__

_EXPORTS = {
    "Design": "mascot.design.resolved", "load_design": "mascot.design.loader", "loads_design": "mascot.design.loader",
    "MascotError": "mascot.kernel.errors", "DesignError": "mascot.kernel.errors", "UsageError": "mascot.kernel.errors",
    "SolverError": "mascot.kernel.errors", "BuildError": "mascot.kernel.errors",
    "check_design": "mascot.verify.check", "CheckReport": "mascot.verify.check",
    "synth_constants": "mascot.verify.synth.constants", "synth_gains": "mascot.verify.synth.gains",
    "synthesize": "mascot.verify.synth.pipeline", "region_certificate": "mascot.verify.region",
    "ContradictionError": "mascot.kernel.errors", "ToolError": "mascot.kernel.errors",
    "build_closed_loop": "mascot.symbolic.closed_loop",
    "simulate_design": "mascot.simulate.backends",
    "to_control": "mascot.simulate.control_systems", "initial_state": "mascot.simulate.control_systems",
    "linearize": "mascot.simulate.linearize", "linearized_poles": "mascot.simulate.linearize",
    "compute_metrics": "mascot.simulate.metrics",
    "generate_project": "mascot.simulate.compiled.project", "run_sweep": "mascot.sweep.run",
    "build_report": "mascot.reports.pdf",
}

__all__ = sorted(_EXPORTS) + ["__version__"]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
