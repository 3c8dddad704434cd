"""PDF stability reports.

- :mod:`.build`: runs what a report needs and compiles it with Typst (no partial PDF).
- :mod:`.context`: the report's data as JSON for the template.
- :mod:`.mathfmt`: numbers, matrices and design expressions as Typst math.
- :mod:`.simulation_section`: the simulation section (runs, metrics, claims, Lyapunov audit).
- :mod:`.figures`: the simulation figures (the paper's Figs. 3-15) of `mascot simulate`.
- :mod:`.report_figures`: the report's condensed figures (small multiples, decimated).
- :mod:`.graph_figure`, :mod:`.lyapunov_figure`: the graph and the Lyapunov audit drawn.
- :mod:`.synthesis_section`: the synthesis section (constants, certificate, gains).
- :mod:`.codegen_section`: the generated-code section (validation figures).
- :mod:`.sweep_section`: the sweep section (`mascot report --sweep`: a results file summarised).
- ``template.typ``: the Typst template.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "build_report": ".build", "report_date": ".build", "report_timestamp": ".build",
    "report_figures": ".report_figures", "envelope": ".report_figures", "symlog_ticks": ".report_figures",
    "prose": ".mathfmt", "num_column": ".mathfmt", "plain": ".mathfmt",
    "simulation_section": ".simulation_section",
    "codegen_text": ".codegen_section", "report_section": ".codegen_section",
    "synthesis_section": ".synthesis_section",
    "SweepTable": ".sweep_section", "read_results": ".sweep_section", "summarise": ".sweep_section",
    "sweep_section": ".sweep_section", "REQUIRED_COLUMNS": ".sweep_section", "WORST_ROWS": ".sweep_section",
    "report_context": ".context", "versions": ".context", "assumptions_from_text": ".context",
    "TOOL_CHOICES": ".context",
    "write_figures": ".figures", "MODEL_LABELS": ".figures", "DPI": ".figures",
    "draw_graph": ".graph_figure",
    "draw_lyapunov": ".lyapunov_figure",
    "num": ".mathfmt", "num_math": ".mathfmt", "matrix": ".mathfmt", "expression": ".mathfmt",
    "GREEK": ".mathfmt",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
