"""C code of the controllers, generated from the CasADi laws.

One module per concept: :mod:`.naming` (names fixed by rule, sanitised), :mod:`.project_spec`
(what is generated: distinct controllers and plants, CSR graph, layout, cross-checked),
:mod:`.functions` (CasADi generation in one place: register, then generate),
:mod:`.discrete_update` (the controller's discrete update), :mod:`.controller_files` (the
controller C of a design), :mod:`.agent_library` (``mascot_agent.h``/``.c``),
:mod:`.example` (``main.c``), :mod:`.operating_points` (operating points, random inputs),
:mod:`.ctext` (finishing CasADi's text: warning-free, true single precision),
:mod:`.c_literals` (numbers and tables as C), :mod:`.generated_files` (code without
comments, safe writes, templates), :mod:`.toolchain` (the C compiler, make, external tools).

A whole project (the controllers with the closed-loop simulator, build files and the
manifest) is written by :mod:`mascot.simulate.compiled.project`; FMUs, embedded targets
and the validation of the generated code are :mod:`mascot.deploy`. See docs/codegen.md.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "CFLAGS": ".toolchain", "compiler": ".toolchain", "have_compiler": ".toolchain", "make": ".toolchain",
    "run_tool": ".toolchain",
    "code_text": ".generated_files", "check_out_dir": ".generated_files", "versions_line": ".generated_files",
    "write_files": ".generated_files", "template_text": ".generated_files",
    "register_controllers": ".controller_files", "update_info": ".controller_files",
    "controller_texts": ".controller_files",
    "ControllerSpec": ".project_spec", "PlantSpec": ".project_spec", "CodegenSpec": ".project_spec",
    "network_spec": ".project_spec",
    "finish_source": ".ctext", "c_double": ".c_literals", "c_table": ".c_literals",
    "FunctionRegistry": ".functions", "WorkSize": ".functions", "REALS": ".functions",
    "operating_point": ".operating_points", "random_inputs": ".operating_points",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
