"""Deployment of the generated code: its validation against CasADi, FMI 2.0 FMUs, embedded targets.

- :mod:`.validation`: the compiled controllers (ctypes) and the compiled closed loop
  against the CasADi Functions and the CasADi RK4 backend (``mascot codegen --build``).
- :mod:`.fmu`: FMI 2.0 co-simulation FMUs of a generated project: what each exposes
  (:mod:`.fmu.interface`), ``modelDescription.xml`` (:mod:`.fmu.model_description`), the
  FMU folders, their build and deterministic archives (:mod:`.fmu.writer`), FMPy's
  validation and the closed-loop FMU against the compiled simulator (:mod:`.fmu.check`);
  C templates in ``fmu/templates/``.
- :mod:`.targets`: Cortex-M test images: the cores and tools (:mod:`.targets.boards`),
  the image folder, its program and data (:mod:`.targets.image`), the build, the QEMU run,
  the comparison and the sizes (:mod:`.targets.qemu_run`); templates in ``targets/templates/``.

This layer sits above the simulation (:mod:`mascot.simulate`, whose compiled simulator
it compares with) and below the sweeps, reports and the command line.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "validate_project": ".validation", "CONTROLLER_TOL": ".validation", "FLOAT_CONTROLLER_TOL": ".validation",
    "SIMULATION_TOL": ".validation", "DEFAULT_HORIZON": ".validation", "validate_controllers": ".validation",
    "validate_simulation": ".validation", "check_validation": ".validation", "deviation": ".validation",
    "write_fmus": ".fmu.writer", "build_fmus": ".fmu.writer", "zip_fmu": ".fmu.writer", "fmi_headers": ".fmu.writer",
    "check_fmu_design": ".fmu.writer", "FmuSpec": ".fmu.interface", "closed_loop_fmu": ".fmu.interface",
    "controller_fmu": ".fmu.interface", "model_description": ".fmu.model_description", "check_fmus": ".fmu.check",
    "FMU_TOL": ".fmu.check",
    "Target": ".targets.boards", "TARGETS": ".targets.boards", "get_target": ".targets.boards",
    "missing_tools": ".targets.boards", "write_target": ".targets.image", "run_target": ".targets.qemu_run",
    "TARGET_TOL": ".targets.qemu_run",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
