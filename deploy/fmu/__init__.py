"""FMI 2.0 co-simulation FMUs (``mascot codegen --fmu``): interface, model description, writer, check."""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "FmuSpec": ".interface", "closed_loop_fmu": ".interface", "controller_fmu": ".interface",
    "model_description": ".model_description", "write_fmus": ".writer", "build_fmus": ".writer",
    "zip_fmu": ".writer", "fmi_headers": ".writer", "check_fmu_design": ".writer", "check_platform": ".writer",
    "check_fmus": ".check", "FMU_TOL": ".check",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
