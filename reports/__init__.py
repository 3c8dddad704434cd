"""PDF stability reports.

- :mod:`.pdf`: runs what a report needs and compiles it with Typst (no partial PDF).
- :mod:`.context`: the report's data as JSON for the template.
- :mod:`.mathfmt`: numbers, matrices and design expressions as Typst math.
- :mod:`.simulation_section`: the simulation section (runs, metrics, claims, Lyapunov audit).
- :mod:`.paper_figures`: the simulation figures (the paper's Figs. 3-15) of `mascot simulate`.
- :mod:`.small_multiples`: the report's condensed figures (small multiples, decimated).
- :mod:`.graph_figure`, :mod:`.lyapunov_figure`: the graph and the Lyapunov audit drawn.
- :mod:`.synthesis_section`: the synthesis section (constants, certificate, gains).
- :mod:`.codegen_section`: the generated-code section (validation figures).
- :mod:`.sweep_section`: the sweep section (`mascot report --sweep`: a results file summarised).
- ``template.typ``: the Typst template.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "build_report": ".pdf", "report_date": ".pdf", "report_timestamp": ".pdf",
    "report_figures": ".small_multiples", "envelope": ".small_multiples", "symlog_ticks": ".small_multiples",
    "prose": ".mathfmt", "num_column": ".mathfmt", "plain": ".mathfmt",
    "simulation_section": ".simulation_section",
    "codegen_text": ".codegen_section", "report_section": ".codegen_section",
    "synthesis_section": ".synthesis_section",
    "SweepTable": ".sweep_section", "read_results": ".sweep_section", "summarise": ".sweep_section",
    "sweep_section": ".sweep_section", "REQUIRED_COLUMNS": ".sweep_section", "WORST_ROWS": ".sweep_section",
    "report_context": ".context", "versions": ".context", "assumptions_from_text": ".context",
    "TOOL_CHOICES": ".context",
    "write_figures": ".paper_figures", "MODEL_LABELS": ".paper_figures", "DPI": ".paper_figures",
    "draw_graph": ".graph_figure",
    "draw_lyapunov": ".lyapunov_figure",
    "num": ".mathfmt", "num_math": ".mathfmt", "matrix": ".mathfmt", "expression": ".mathfmt",
    "GREEK": ".mathfmt",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
