"""Embedded targets of ``mascot codegen --target``: the cores, their tools and the test-image folder.

A target is an ARM Cortex-M core with the QEMU MPS2 board model that has it:

==============  ===============================================  ==================
``--target``    compiler flags (arm-none-eabi-gcc 12)              QEMU machine
==============  ===============================================  ==================
``cortex-m4f``  ``-mcpu=cortex-m4 -mthumb -mfloat-abi=hard        ``mps2-an386``
                -mfpu=fpv4-sp-d16`` (single-precision FPU)
``cortex-m3``   ``-mcpu=cortex-m3 -mthumb -mfloat-abi=soft``      ``mps2-an385``
                (no FPU: float and double in software)
==============  ===============================================  ==================

:func:`write_target` adds the folder ``target/`` to a generated project: the
freestanding test image (``startup.c`` with the vector table, ``mps2.ld``, newlib with
semihosting for output), its test program and data (:mod:`.target_image`) and a
``Makefile`` that also builds the same test program for the host (``test_host``).
Building and running it is :mod:`.target_run`. The tools are the Debian packages
``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi`` and ``qemu-system-arm``.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from mascot.kernel.errors import UsageError
from . import naming
from .target_image import STEPS, test_data_header, test_main_source

__all__ = ["Target", "TARGETS", "TARGET_DIR", "TOOLS", "get_target", "missing_tools", "write_target"]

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


def _template(name: str, subs: dict[str, str]) -> str:
    text = resources.files("mascot.codegen").joinpath("templates", name).read_text(encoding="utf-8")
    for k, v in subs.items():
        text = text.replace(f"@@{k}@@", v)
    return text


def write_target(gen, target: Target, steps: int = STEPS) -> list[str]:
    """Write ``target/`` into the generated project ``gen`` (:class:`.generate.Generated`); return its files.

    The files are relative to the project folder (``target/Makefile``, ...).
    """
    from mascot.kernel.files import write_file

    folder = Path(gen.out_dir) / TARGET_DIR
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise UsageError(f"{folder} exists and is not a folder", option="-o")
    folder.mkdir(exist_ok=True)
    spec = gen.spec
    ctrl_src = " ".join(f"{naming.ctrl_file(cs.index)}.c" for cs in spec.controllers)
    subs = {"GENERATOR": naming.GENERATOR_VERSION, "TARGET": target.name, "MACHINE": target.machine,
            "CPU_FLAGS": target.cpu_flags, "CTRL_SRC": ctrl_src}
    texts = {
        "Makefile": _template("target_Makefile.in", subs),
        "mps2.ld": _template("target_mps2.ld", subs),
        "startup.c": _template("target_startup.c", subs),
        "test_main.c": test_main_source(spec),
        "test_data.h": test_data_header(spec, gen.real, gen.manifest["step"], steps),
    }
    for name, text in texts.items():
        write_file(folder / name, text, option="-o", replace=gen.force)
    return [f"{TARGET_DIR}/{name}" for name in texts]
