"""PDF stability reports.

- :mod:`.build`: runs what a report needs and compiles it with Typst (no partial PDF).
- :mod:`.context`: the report's data as JSON for the template.
- :mod:`.mathfmt`: numbers, matrices and design expressions as Typst math.
- :mod:`.figures`: the simulation figures (the paper's Figs. 3-15).
- :mod:`.graph_figure`, :mod:`.lyapunov_figure`: the graph and the Lyapunov audit drawn.
- :mod:`.synthesis_section`: the synthesis section (constants, certificate, gains).
- :mod:`.sweep_section`: the sweep section (`mascot report --sweep`: a results file summarised).
- ``template.typ``: the Typst template.
"""
