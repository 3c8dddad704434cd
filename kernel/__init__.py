"""The kernel every layer uses: errors, safe files, limits, lazy exports, the version.

- :mod:`.errors`: every exception mascot raises on purpose (DesignError with the key path,
  UsageError naming an option, SolverError, ToolError and BuildError, ContradictionError)
  and MascotWarning.
- :mod:`.files`: safe file access: atomic writes never through a symbolic link, reads of
  regular files only, output folders without links below them.
- :mod:`.limits`: what a request costs, estimated before any work, and the limits mascot enforces.
- :mod:`.lazy_exports`: how every package shows its face (names re-exported, modules
  imported on first use).
- :mod:`.version`: the version of mascot.

Nothing here imports another mascot layer.
"""

from .lazy_exports import lazy_exports

_EXPORTS = {
    "MascotError": ".errors", "DesignError": ".errors", "UsageError": ".errors", "SolverError": ".errors",
    "ToolError": ".errors", "BuildError": ".errors", "ContradictionError": ".errors", "MascotWarning": ".errors",
    "atomic_file": ".files", "write_file": ".files", "refuse_link": ".files", "open_append": ".files",
    "read_regular_file": ".files", "file_kind": ".files", "check_writable": ".files", "check_replaceable": ".files",
    "refuse_links_below": ".files", "check_output_folder": ".files",
    "MAX_STEPS": ".limits", "MAX_STATE_STEPS": ".limits", "MAX_TRAJECTORY_BYTES": ".limits",
    "MAX_TOPOLOGY_BYTES": ".limits", "MAX_MAGNITUDE": ".limits", "MIN_POSITIVE": ".limits", "MAX_DERIVED": ".limits",
    "MAX_WORKERS_PER_CPU": ".limits", "check_run_size": ".limits", "check_topologies": ".limits",
    "__version__": ".version",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
