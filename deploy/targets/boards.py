"""Embedded targets of ``mascot codegen --target``: the cores and the tools they need.

A target is an ARM Cortex-M core with the QEMU MPS2 board model that has it:

==============  ===============================================  ==================
``--target``    compiler flags (arm-none-eabi-gcc 12)              QEMU machine
==============  ===============================================  ==================
``cortex-m4f``  ``-mcpu=cortex-m4 -mthumb -mfloat-abi=hard        ``mps2-an386``
                -mfpu=fpv4-sp-d16`` (single-precision FPU)
``cortex-m3``   ``-mcpu=cortex-m3 -mthumb -mfloat-abi=soft``      ``mps2-an385``
                (no FPU: float and double in software)
==============  ===============================================  ==================

The test image written into a generated project's ``target/`` folder is :mod:`.image`
(:func:`~.image.write_target`); building it and running it in QEMU is :mod:`.qemu_run`. The tools are the Debian packages
``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi`` and ``qemu-system-arm``.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass

from mascot.kernel.errors import UsageError

__all__ = ["Target", "TARGETS", "TARGET_DIR", "TOOLS", "get_target", "missing_tools"]

TARGET_DIR = "target"
#: The programs a target build needs, and the Debian package of each.
TOOLS = {"arm-none-eabi-gcc": "gcc-arm-none-eabi", "arm-none-eabi-size": "binutils-arm-none-eabi",
         "arm-none-eabi-nm": "binutils-arm-none-eabi", "qemu-system-arm": "qemu-system-arm", "make": "make"}


@dataclass(frozen=True)
class Target:
    """One embedded target: ``name`` (the ``--target`` value), ``cpu_flags``, QEMU ``machine``, ``fpu``."""

    name: str
    cpu_flags: str
    machine: str
    fpu: str


TARGETS = {
    "cortex-m4f": Target("cortex-m4f", "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16", "mps2-an386",
                         "single-precision FPU (FPv4-SP)"),
    "cortex-m3": Target("cortex-m3", "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft", "mps2-an385",
                        "no FPU (software floating point)"),
}


def get_target(name: str) -> Target:
    """The :class:`Target` called ``name``; UsageError naming ``--target`` otherwise."""
    try:
        return TARGETS[name]
    except KeyError:
        raise UsageError(f"unknown target {name!r}, expected one of {', '.join(TARGETS)}",
                         option="--target") from None


def missing_tools() -> list[str]:
    """The programs of :data:`TOOLS` not on PATH (empty: a target build can run here)."""
    return [t for t in TOOLS if shutil.which(t) is None]
