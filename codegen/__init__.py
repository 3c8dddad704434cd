"""C code generation from the CasADi controller, and the compiled closed-loop simulator.

One module per concept: :mod:`.naming` (names fixed by rule, sanitised), :mod:`.spec`
(what is generated: distinct controllers and plants, CSR graph, layout, cross-checked),
:mod:`.functions` (CasADi generation in one place: register, then generate),
:mod:`.update` (the discrete update), :mod:`.jacobian` (the closed loop's per-agent Jacobian blocks, for
the Rosenbrock method), :mod:`.header` (``mascot_agent.h``/``.c``),
:mod:`.network_c` (``mascot_network.h``), :mod:`.example` (``main.c``), :mod:`.generate`
(a whole project and its manifest hash), :mod:`.build` (make, the build cache),
:mod:`.samples` (operating points, random inputs), :mod:`.csim` (the C simulation
backend), :mod:`.validate` (C against CasADi), :mod:`.ctext` (finishing CasADi's text:
warning-free, true single precision), :mod:`.targets` (Cortex-M targets, the test-image
folder), :mod:`.target_image` (its test program and data), :mod:`.target_run` (build, QEMU,
comparison, sizes), :mod:`.fmu_spec` (what each FMI 2.0 FMU exposes: variables, value
references, its C configuration), :mod:`.fmu_xml` (``modelDescription.xml``), :mod:`.fmu`
(the FMU folders, their build and deterministic archives), :mod:`.fmu_check` (FMPy's
validation and the closed-loop FMU against the compiled simulator). C templates:
``templates/`` (simulator, Dormand-Prince, Rosenbrock, Makefile, CMakeLists.txt, ``target_*`` for the
test image, ``fmu_*`` for the FMUs).
See docs/codegen.md.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "BuildError": ".build", "CFLAGS": ".build", "cache_root": ".build", "compiler": ".build",
    "have_compiler": ".build", "make": ".build", "build_hash": ".build", "cached_build": ".build",
    "RawRun": ".csim", "read_raw": ".csim", "run_simulator": ".csim", "simulate_c": ".csim", "STATUS": ".csim",
    "METHODS": ".csim", "TOLERANCES": ".csim", "ADAPTIVE": ".csim", "ROSENBROCK": ".csim",
    "Generated": ".generate", "generate_project": ".generate", "project_hash": ".generate",
    "structure_hash": ".generate", "code_text": ".generate", "check_out_dir": ".generate",
    "versions_line": ".generate", "RUNTIME_FILES": ".generate",
    "ControllerSpec": ".spec", "PlantSpec": ".spec", "CodegenSpec": ".spec", "network_spec": ".spec",
    "validate_project": ".validate", "CONTROLLER_TOL": ".validate", "SIMULATION_TOL": ".validate",
    "DEFAULT_HORIZON": ".validate", "validate_controllers": ".validate", "validate_simulation": ".validate",
    "deviation": ".validate",
    "RuntimeInputs": ".inputs", "runtime_inputs": ".inputs", "write_inputs": ".inputs", "read_inputs": ".inputs",
    "inputs_header": ".inputs",
    "finish_source": ".ctext", "Target": ".targets", "TARGETS": ".targets", "get_target": ".targets",
    "missing_tools": ".targets", "write_target": ".targets", "run_target": ".target_run", "TARGET_TOL": ".target_run",
    "FLOAT_CONTROLLER_TOL": ".validate",
    "write_fmus": ".fmu", "build_fmus": ".fmu", "zip_fmu": ".fmu", "fmi_headers": ".fmu", "check_fmu_design": ".fmu",
    "FmuSpec": ".fmu_spec", "closed_loop_fmu": ".fmu_spec", "controller_fmu": ".fmu_spec",
    "model_description": ".fmu_xml", "check_fmus": ".fmu_check", "FMU_TOL": ".fmu_check",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

