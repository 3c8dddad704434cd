"""Writing a generated project: the controller C, the closed-loop simulator, build files and a manifest.

:func:`generate_project` writes into ``out_dir`` (new or empty; a non-empty one only with
``force``) the controller C of :mod:`mascot.codegen.controller_files` (per distinct
controller c ``mascot_ctrl<c>.c/.h``, ``mascot_agent.h``/``mascot_agent.c``, ``main.c``)
and the simulator that runs them in closed loop: ``mascot_model.c/.h`` (CasADi: plants,
leader, the consensus signal and the per-agent Jacobian blocks of :mod:`.jacobian_blocks`,
always double), ``mascot_network.h`` (:mod:`.network_header`), ``mascot_inputs.h`` (the
default runtime inputs, :mod:`.runtime_inputs`), ``mascot_sim.c`` (``templates/simulator.c``),
``mascot_dopri.h`` (``templates/dormand_prince.h``), ``mascot_ros.h`` (the Rosenbrock
method: ``templates/rosenbrock_tableaux.h``, ``sparse_lu.h``, ``rosenbrock_step.h``,
``rosenbrock_run.h`` joined), ``mascot_auto.h`` (``templates/auto_switch.h``), ``mascot_vern.h``
(Verner's 6(5) pair: ``templates/verner_tableau.h``, rendered by :mod:`.verner_tableau`, and
``verner.h``), then ``Makefile``, ``CMakeLists.txt`` and
``mascot_codegen.json``. The manifest's ``hash`` (:func:`project_hash`: generator
version, CasADi version, design text, variant, switches, real type) names the design
the project was generated from; its ``structure`` (:func:`structure_hash`: the sha256 of
the code, comments removed, of every file but the runtime defaults ``mascot_inputs.h``,
the example ``main.c`` and the manifest) is the same for every design that differs only
in runtime inputs, and keys the build cache (:mod:`.build_cache`).

Every file is written through :func:`mascot.codegen.generated_files.write_files`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from mascot.codegen import naming
from mascot.codegen.controller_files import controller_texts, register_controllers, update_info
from mascot.codegen.functions import REALS, FunctionRegistry, WorkSize
from mascot.codegen.generated_files import check_out_dir, code_text, template_text, versions_line, write_files
from mascot.codegen.project_spec import CodegenSpec, network_spec
from mascot.kernel.errors import UsageError
from mascot.simulate.output_grid import output_step_for
from .jacobian_blocks import register_jacobians
from .network_header import network_header
from .runtime_inputs import inputs_header

__all__ = ["Generated", "generate_project", "project_hash", "structure_hash", "RUNTIME_FILES", "SIMULATOR_TEMPLATES"]

#: Files that hold the generating design's runtime inputs (or only use them): not part of the structure.
RUNTIME_FILES = (naming.INPUTS_HEADER, naming.EXAMPLE_SOURCE, naming.MANIFEST)

#: The simulator's files in a project, each from the templates (``templates/``) joined in order.
SIMULATOR_TEMPLATES = {
    naming.SIM_SOURCE: ("simulator.c",),
    "mascot_dopri.h": ("dormand_prince.h",),
    "mascot_ros.h": ("rosenbrock_tableaux.h", "sparse_lu.h", "rosenbrock_step.h", "rosenbrock_run.h"),
    "mascot_auto.h": ("auto_switch.h",),
    "mascot_vern.h": ("verner_tableau.h", "verner.h"),
}

_PACKAGE = "mascot.simulate.compiled"


@dataclass(frozen=True)
class Generated:
    """A generated project: its folder, spec, written files, work sizes and manifest.

    ``force``: the project was generated with ``force`` (``--force``): the files written
    into it later (the target image, the FMUs) may replace existing ones too; without it
    each is written only where no file is (:func:`mascot.kernel.files.write_file`,
    ``replace=False``).
    """

    out_dir: Path
    spec: CodegenSpec
    files: tuple[str, ...]
    sizes: dict[str, WorkSize]
    manifest: dict
    real: str
    force: bool = False


@functools.lru_cache(maxsize=1)
def _templates_sha() -> str:
    """sha256 of the simulator's templates: a changed template is a new project even at the same generator version."""
    text = "".join(template_text(_PACKAGE, parts) for _, parts in sorted(SIMULATOR_TEMPLATES.items()))
    return hashlib.sha256(text.encode()).hexdigest()


def project_hash(design, variant: str | None, observer: bool, network: bool, real: str) -> str:
    """sha256 of everything the generated sources depend on (see the module docstring)."""
    key = {"generator": naming.GENERATOR_VERSION, "casadi": ca.__version__, "design": design.text_sha256,
           "variant": variant, "observer": bool(observer), "network": bool(network), "real": real,
           "templates": _templates_sha()}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def structure_hash(out_dir: Path, files: list[str]) -> str:
    """sha256 of the code of ``files`` (:func:`~mascot.codegen.generated_files.code_text`), leaving out
    :data:`RUNTIME_FILES`."""
    kept = {f: hashlib.sha256(code_text(Path(out_dir) / f)).hexdigest() for f in sorted(files)
            if f not in RUNTIME_FILES}
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()


def register_model(reg: FunctionRegistry, spec: CodegenSpec) -> None:
    """Register into ``reg`` the simulator's CasADi functions (``mascot_model``): plants, leader, z¹, Jacobians."""
    for ps in spec.plants:
        reg.register_function(naming.MODEL_FILE, ps.name, ps.function)
    reg.register_function(naming.MODEL_FILE, naming.leader_name(spec.prefix), spec.leader)
    for cs in spec.controllers:  # the simulator's z1 signal (-s z1), (16)
        reg.register_function(naming.MODEL_FILE, naming.consensus_name(spec.prefix, cs.index), cs.controller.consensus)
    register_jacobians(reg, spec)


def generate_project(design, out_dir: Path, *, variant: str | None = None, observer: bool = True,
                     network: bool = True, real: str = "double", force: bool = False) -> Generated:
    """Generate the C project of ``design`` into ``out_dir`` (see the module docstring).

    Raises
    ------
    UsageError
        ``out_dir`` is a file, not empty without ``force``, or holds a symbolic link (``-o``); an
        unknown ``real`` (``--float``).
    """
    if real not in REALS:
        raise UsageError(f"unknown real type {real!r}, expected one of {', '.join(REALS)}", option="--float")
    out_dir = Path(out_dir)
    check_out_dir(out_dir, force)
    spec = network_spec(design, variant, observer=observer, network=network)
    out_dir.mkdir(parents=True, exist_ok=True)
    reg = register_controllers(spec)
    register_model(reg, spec)
    with tempfile.TemporaryDirectory(prefix="mascot-codegen-") as tmp:  # CasADi writes here, then copied safely
        sizes = reg.generate(Path(tmp), real, double=(naming.MODEL_FILE,))
        generated = {f"{f}.{e}": (Path(tmp) / f"{f}.{e}").read_bytes() for f in reg.files for e in ("c", "h")}
    sim = design.simulation
    output_step = output_step_for(sim.t_final, sim.step)
    info = update_info(spec, sim.step)
    versions = versions_line()
    ctrl_src = " ".join(f"{naming.ctrl_file(cs.index)}.c" for cs in spec.controllers)
    subs = {"DESIGN": naming.c_identifier(spec.design), "GENERATOR": naming.GENERATOR_VERSION, "REAL": real,
            "CTRL_SRC": ctrl_src}
    texts = {
        **controller_texts(spec, design, sizes, info, real, versions),
        naming.NETWORK_HEADER: network_header(spec, sizes, sim.step, sim.t_final, output_step),
        naming.INPUTS_HEADER: inputs_header(spec, design),
        **{name: template_text(_PACKAGE, parts) for name, parts in SIMULATOR_TEMPLATES.items()},
        "Makefile": template_text(_PACKAGE, "Makefile.in", subs),
        "CMakeLists.txt": template_text(_PACKAGE, "CMakeLists.txt.in", subs),
    }
    write_files(out_dir, {**generated, **{name: text.encode("utf-8") for name, text in texts.items()}}, replace=force)
    files = sorted([*texts, *(f"{f}.{e}" for f in reg.files for e in ("c", "h"))])
    digests = {f: hashlib.sha256((out_dir / f).read_bytes()).hexdigest() for f in files}
    manifest = {
        "format": "mascot-codegen", "version": 1, "generator": naming.GENERATOR_VERSION, "casadi": ca.__version__,
        "hash": project_hash(design, variant, observer, network, real), "structure": structure_hash(out_dir, files),
        "design": design.name,
        "design_sha256": design.text_sha256, "variant": variant, "observer": bool(observer),
        "network": bool(network), "real": real, "prefix": spec.prefix, "step": sim.step,
        "controllers": [{"index": cs.index, "name": cs.name, "agents": list(cs.agents),
                         "pinned": bool(cs.controller.pinned), "neighbours": list(cs.controller.neighbours),
                         "nxi": cs.nxi, "update": info[cs.index]} for cs in spec.controllers],
        "work": {k: vars(v) for k, v in sizes.items()}, "files": digests,
    }
    write_files(out_dir, {naming.MANIFEST: (json.dumps(manifest, indent=1, allow_nan=False, default=str) + "\n")
                          .encode("utf-8")}, replace=force)
    return Generated(out_dir, spec, tuple([*files, naming.MANIFEST]), sizes, manifest, real, force)
