"""FMI 2.0 co-simulation FMUs of a generated project: write, compile (system C compiler), zip.

``mascot codegen DESIGN --fmu -o DIR`` (:func:`write_fmus`) writes, beside the C project,
one folder per FMU under ``DIR/fmu/<modelIdentifier>/`` in the layout of an unpacked FMU:
``modelDescription.xml`` (:mod:`.model_description`, variables from :mod:`.interface`) and
``sources/`` (everything the binary is compiled from: the FMU's C file of ``templates/``,
``fmu_common.h``, ``fmu_config.h``, copies of the generated project's files it needs, a
wrapper per CasADi file, and the FMI 2.0 headers ``fmi2Functions.h``,
``fmi2FunctionTypes.h``, ``fmi2TypesPlatform.h`` copied from the installed FMPy package,
never typed in), plus ``DIR/fmu/Makefile``. With ``--build`` (:func:`build_fmus`) that
Makefile compiles each FMU's ``binaries/linux64/<modelIdentifier>.so`` from its own
``sources/`` with the system C compiler (``$CC`` or ``cc``; C99, libm only, ``-fPIC
-ffp-contract=off -fvisibility=hidden``, never ``-ffast-math``), and every folder is zipped
into ``DIR/<name>_closed_loop.fmu`` / ``DIR/<name>_controller_<i>.fmu`` (:func:`zip_fmu`:
entries sorted, fixed timestamps and permissions, so the same build gives the same bytes).

A design with ``[[faults]]`` is refused (:func:`check_fmu_design`): the generated C
contains no faults, so its FMU would silently simulate another system. Controller FMUs
are written for at most :data:`MAX_CONTROLLER_FMUS` agents (one archive and one compile
per agent); larger designs get the closed-loop FMU only, and the summary says so.
"""

from __future__ import annotations

import hashlib
import importlib.util
import io
import platform
import shutil
import sys
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.files import refuse_links_below, write_file
from mascot.codegen import naming
from mascot.codegen.generated_files import template_text
from .interface import FmuSpec, closed_loop_fmu, controller_fmu, unit_wrapper
from .model_description import model_description

if TYPE_CHECKING:
    from mascot.design.resolved import Design
    from mascot.simulate.compiled.project import Generated

__all__ = ["FMU_DIR", "PLATFORM", "FMI_HEADERS", "MAX_CONTROLLER_FMUS", "INSTALL_HINT", "FMU_CFLAGS", "fmi_headers",
           "check_fmu_design", "check_platform", "fmu_specs", "write_fmus", "build_fmus", "zip_fmu"]

FMU_DIR = "fmu"
#: The FMI 2.0 platform folder of the binaries mascot builds.
PLATFORM = "linux64"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: Agents up to which a controller FMU is written per agent.
MAX_CONTROLLER_FMUS = 64
INSTALL_HINT = "pip install 'mascot[fmu]'"
#: Flags of every FMU binary (the Makefile adds $(CFLAGS), default -O2).
FMU_CFLAGS = "-std=c99 -fPIC -ffp-contract=off -fvisibility=hidden -Wall -Wextra"
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers FMPy ships (``fmpy/c-code``), found without importing FMPy.

    Raises
    ------
    UsageError
        FMPy is not installed, or its folder lacks a header (``--fmu``).
    """
    found = importlib.util.find_spec("fmpy")
    if found is None or not found.submodule_search_locations:
        raise UsageError(f"needs FMPy (its FMI 2.0 headers, and the validation): {INSTALL_HINT}", option="--fmu")
    folder = Path(list(found.submodule_search_locations)[0]) / "c-code"
    missing = [h for h in FMI_HEADERS if not (folder / h).is_file()]
    if missing:
        raise UsageError(f"the installed FMPy has no {', '.join(missing)} in {folder}; reinstall it: {INSTALL_HINT}",
                         option="--fmu")
    return folder


def check_fmu_design(design: Design) -> None:
    """Refuse a design the FMUs cannot represent: one with ``[[faults]]`` (key ``faults``).

    Raises
    ------
    DesignError
    """
    if design.faults:
        raise DesignError(f"the design schedules {len(design.faults)} fault(s); the generated C (and so an FMU) "
                          "has no faults and would simulate the design without them. Remove [[faults]] to export "
                          "the fault-free loop (mascot simulate runs the faults, python backend)", key="faults",
                          source=getattr(design, "source", None))


def check_platform() -> None:
    """Refuse ``--build`` where mascot cannot build ``binaries/linux64`` (64-bit x86 Linux only)."""
    machine = platform.machine().lower()
    if not (sys.platform.startswith("linux") and machine in ("x86_64", "amd64")):
        raise UsageError(f"FMU binaries are built for {PLATFORM} (64-bit x86 Linux) only, this is {sys.platform} "
                         f"{machine}; without --build the FMU sources are written", option="--build")


def fmu_specs(gen: Generated, design: Design) -> tuple[list[FmuSpec], str | None]:
    """The FMUs of ``gen``: the closed loop, then one controller per agent; and why controllers were skipped."""
    specs = [closed_loop_fmu(gen, design)]
    N = gen.spec.N
    if N > MAX_CONTROLLER_FMUS:
        return specs, (f"{N} agents: no controller FMUs (written for at most {MAX_CONTROLLER_FMUS} agents, one "
                       "archive and one compile each); the closed-loop FMU holds every controller")
    return specs + [controller_fmu(gen, design, i) for i in range(1, N + 1)], None


def _template(name: str) -> str:
    return template_text("mascot.deploy.fmu", name, {"GENERATOR": naming.GENERATOR_VERSION})


def _folder(path: Path) -> Path:
    """``path`` as a folder to write into: created, never a link."""
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise UsageError(f"{path} exists and is not a folder (mascot does not write through links)", option="-o")
    path.mkdir(parents=True, exist_ok=True)
    return path


def _makefile(specs: list[FmuSpec]) -> str:
    rules, targets = [], []
    for s in specs:
        lib = f"{s.identifier}/binaries/{PLATFORM}/{s.identifier}.so"
        srcs = " ".join(f"{s.identifier}/sources/{f}" for f in s.source_files)
        targets.append(lib)
        rules.append(f"{lib}: $(wildcard {s.identifier}/sources/*)\n\t@mkdir -p {s.identifier}/binaries/{PLATFORM}\n"
                     f"\t$(CC) $(FMU_CFLAGS) $(CFLAGS) -shared -I{s.identifier}/sources -o $@ {srcs} $(LDLIBS)\n")
    return f"""# Makefile of the FMUs (FMI 2.0 co-simulation). Generated by mascot ({naming.GENERATOR_VERSION}).
#   make     every FMU's binaries/{PLATFORM}/<modelIdentifier>.so, from that FMU's own sources/
#            (a C99 compiler and libm only); `mascot codegen --fmu --build` runs it and zips
#            each folder into ../<name>_closed_loop.fmu, ../<name>_controller_<i>.fmu.
# Never add -ffast-math: it changes results and can hide NaN.
CC ?= cc
CFLAGS ?= -O2
FMU_CFLAGS = {FMU_CFLAGS}
LDLIBS = -lm

all: {' '.join(targets)}

{chr(10).join(rules)}
clean:
	rm -rf {' '.join(f'{s.identifier}/binaries' for s in specs)}

.PHONY: all clean
"""


def write_fmus(gen: Generated, design: Design) -> dict:
    """Write the FMU folders and their Makefile into ``gen.out_dir/fmu`` (see the module docstring).

    Parameters
    ----------
    gen : Generated
        The project just generated from ``design`` (:func:`mascot.simulate.compiled.project.generate_project`).
    design : Design

    Returns
    -------
    dict
        ``{"folder", "fmus": [{"kind", "agent", "identifier", "file", "guid", "folder",
        "variables", "built": False}], "skipped", "files"}`` (``files`` relative to the
        project folder).

    Raises
    ------
    UsageError
        FMPy missing (``--fmu``), or a path in the way (``-o``).
    DesignError
        A design with ``[[faults]]``.
    """
    headers = fmi_headers()
    check_fmu_design(design)
    specs, skipped = fmu_specs(gen, design)
    root = _folder(Path(gen.out_dir) / FMU_DIR)
    files = []
    common = _template("fmu_common.h")
    for s in specs:
        folder = _folder(root / s.identifier)
        _folder(folder / "sources")
        _remove_stale(folder)
        xml = model_description(model_name=s.model_name, identifier=s.identifier, guid=s.guid,
                                description=s.description, generation_tool=_tool(), version=_version(),
                                variables=list(s.variables), source_files=s.source_files, experiment=s.experiment,
                                units=list(s.units), enumerations=list(s.enumerations))
        contents: dict[str, bytes | str] = {"modelDescription.xml": xml, f"sources/{s.template}": _template(s.template),
                                            "sources/fmu_common.h": common, "sources/fmu_config.h": s.config}
        for stem in s.wrapped:
            contents[f"sources/fmu_unit_{stem}.c"] = unit_wrapper(stem)
        for name in s.project_files:
            contents[f"sources/{name}"] = (Path(gen.out_dir) / name).read_bytes()
        for name in FMI_HEADERS:
            contents[f"sources/{name}"] = (headers / name).read_bytes()
        for name, data in contents.items():
            write_file(folder / name, data, option="-o", replace=gen.force)
            files.append(f"{FMU_DIR}/{s.identifier}/{name}")
    write_file(root / "Makefile", _makefile(specs), option="-o", replace=gen.force)
    files.append(f"{FMU_DIR}/Makefile")
    fmus = [{"kind": s.kind, "agent": s.agent, "identifier": s.identifier, "file": s.file_name, "guid": s.guid,
             "folder": str(root / s.identifier), "variables": len(s.variables), "built": False} for s in specs]
    return {"folder": str(root), "fmus": fmus, "skipped": skipped, "files": files}


def _tool() -> str:
    from mascot.codegen.generated_files import versions_line

    return versions_line()


def _version() -> str:
    from mascot.kernel.version import __version__

    return __version__


def build_fmus(project: Path, fmu: dict, *, force: bool = True) -> dict:
    """Compile every FMU of ``fmu`` (the result of :func:`write_fmus`) and zip it into ``project``.

    Returns ``fmu`` with every entry ``built``, its archive's ``path`` and ``sha256``.
    ``force=False``: an archive is written only where no file is (``--force`` not given).

    Raises
    ------
    UsageError
        Not a 64-bit x86 Linux (``--build``).
    BuildError
        make or the compiler failed.
    """
    from mascot.codegen.toolchain import make

    refuse_links_below(Path(project), option="-o")  # right before make: no FMU's binaries/ is a link
    check_platform()
    make(Path(fmu["folder"]), ("all",))
    out = []
    for entry in fmu["fmus"]:
        dest = zip_fmu(Path(entry["folder"]), Path(project) / entry["file"], replace=force)
        out.append({**entry, "built": True, "path": str(dest),
                    "sha256": hashlib.sha256(dest.read_bytes()).hexdigest()})
    return {**fmu, "fmus": out}


def zip_fmu(folder: Path, dest: Path, *, replace: bool = True) -> Path:
    """Zip the FMU ``folder`` (``modelDescription.xml``, ``sources/``, ``binaries/``) into ``dest``, deterministically.

    Entries are sorted by path, dated 1980-01-01 00:00, mode 0644 (0755 for the binary),
    deflated at level 9; nothing else of the folder (no build leftovers) is included.
    ``replace=False``: ``dest`` is written only where no file is by then.
    """
    folder = Path(folder)
    names = ["modelDescription.xml"] + sorted(
        p.relative_to(folder).as_posix() for sub in ("sources", "binaries") if (folder / sub).is_dir()
        for p in (folder / sub).rglob("*") if p.is_file() and not p.is_symlink())
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name in sorted(names):
            info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix: the mode below is meaningful
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            zf.writestr(info, (folder / name).read_bytes(), compresslevel=9)
    write_file(dest, buf.getvalue(), option="-o", replace=replace)
    return Path(dest)


def _remove_stale(folder: Path) -> None:
    """Remove a previous build's ``binaries/`` under ``folder`` (never through a link): sources change, binaries go."""
    b = Path(folder) / "binaries"
    if b.is_dir() and not b.is_symlink():
        shutil.rmtree(b)
