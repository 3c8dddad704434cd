"""Cortex-M test images (``mascot codegen --target``): the boards, the image, the QEMU run."""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "Target": ".boards", "TARGETS": ".boards", "TARGET_DIR": ".boards", "TOOLS": ".boards", "get_target": ".boards",
    "missing_tools": ".boards", "write_target": ".image", "run_target": ".qemu_run", "TARGET_TOL": ".qemu_run",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
