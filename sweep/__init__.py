"""Parameter sweeps and Monte Carlo campaigns over a design (``mascot sweep``; docs/sweep.md).

- :mod:`.sweep_file`: the sweep file format.
- :mod:`.keys`: design key paths (``agents[2].initial_state[1]``).
- :mod:`.cases`: the cases of a sweep, each a design text with its hash.
- :mod:`.builds`: one compiled simulator per structure, shipped to the workers.
- :mod:`.runtime_plan`: what the runtime-only cases of one build share (the check, the input slots).
- :mod:`.rows`: the columns of a row, the check's part, a failed case's row.
- :mod:`.run`: the cases run serially or on Dask, one row each.
- :mod:`.journal`: finished rows appended as they arrive; reruns skip them.
- :mod:`.results`: the results table, its files, and what a failed case is.
- :mod:`.figure`: the summary figure.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "SweepSpec": ".sweep_file", "VarySpec": ".sweep_file", "RunSpec": ".sweep_file", "GridRange": ".sweep_file", "UniformRange": ".sweep_file",
    "NormalRange": ".sweep_file", "load_sweep": ".sweep_file", "loads_sweep": ".sweep_file", "MAX_CASES": ".sweep_file", "MODES": ".sweep_file",
    "WHATS": ".sweep_file", "BACKENDS": ".sweep_file",
    "Case": ".cases", "parse_key": ".keys", "set_key": ".keys", "expand": ".cases", "vary_values": ".cases",
    "case_hash": ".cases", "base_document": ".cases",
    "SimBuild": ".builds", "prepare_simulator": ".builds", "runtime_key": ".builds",
    "run_case": ".run", "run_cases": ".run", "run_sweep": ".run", "failed_row": ".rows",
    "RuntimePlan": ".runtime_plan", "plan_runtime": ".runtime_plan",
    "journal_path": ".journal", "read_journal": ".journal",
    "RESULT_COLUMNS": ".results", "OUTPUT_SUFFIXES": ".results", "results_table": ".results",
    "write_results": ".results", "is_divergence": ".results", "is_failed": ".results",
    "summary_figure": ".figure",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
