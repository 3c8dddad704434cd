"""Writing a generated project: C sources, headers, build files and a manifest.

:func:`generate_project` writes into ``out_dir`` (new or empty; a non-empty one only with
``force``): per distinct controller c ``mascot_ctrl<c>.c/.h`` (CasADi: the law, its
init and its discrete update), ``mascot_model.c/.h`` (CasADi: plants, leader and the
per-agent Jacobian blocks of :mod:`.jacobian`, for the simulator, always double), the
hand-written-style ``mascot_agent.h``/``mascot_agent.c``
(:mod:`.header`), ``mascot_network.h`` (:mod:`.network_c`), ``mascot_inputs.h`` (the
default runtime inputs, :mod:`.inputs`), ``mascot_sim.c``, ``main.c`` (:mod:`.example`),
``Makefile``, ``CMakeLists.txt`` and ``mascot_codegen.json``. The manifest's ``hash``
(:func:`project_hash`: generator version, CasADi version, design text, variant,
switches, real type) names the design the project was generated from; its
``structure`` (:func:`structure_hash`: the sha256 of the code, comments removed, of
every file but the runtime defaults ``mascot_inputs.h``, the example ``main.c`` and
the manifest) is the same for
every design that differs only in runtime inputs, and keys the build cache.

Every file is written through :func:`mascot.kernel.files.write_file` (CasADi's into a
private temporary folder first): a temporary file beside it renamed into place, never
through a link; :func:`check_out_dir` refuses an output folder holding a symbolic link anywhere below it.
"""

from __future__ import annotations

import hashlib
import json
import re
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca

from mascot.kernel.errors import UsageError
from mascot.kernel.files import check_output_folder, write_file
from . import naming
from .example import example_source
from .functions import REALS, FunctionRegistry, WorkSize
from .header import agent_header, agent_source
from .inputs import inputs_header
from .jacobian import register_jacobians
from .network_c import network_header
from .samples import operating_point, random_inputs
from .spec import CodegenSpec, network_spec
from .update import RK4_STABILITY, internal_rate, update_accuracy, update_expressions

__all__ = ["Generated", "generate_project", "project_hash", "structure_hash", "code_text", "check_out_dir",
           "versions_line", "RUNTIME_FILES"]

#: Files that hold the generating design's runtime inputs (or only use them): not part of the structure.
RUNTIME_FILES = (naming.INPUTS_HEADER, naming.EXAMPLE_SOURCE, naming.MANIFEST)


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


def project_hash(design, variant: str | None, observer: bool, network: bool, real: str) -> str:
    """sha256 of everything the generated sources depend on (see the module docstring)."""
    key = {"generator": naming.GENERATOR_VERSION, "casadi": ca.__version__, "design": design.text_sha256,
           "variant": variant, "observer": bool(observer), "network": bool(network), "real": real}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def code_text(path: Path) -> bytes:
    """A generated file's bytes; for C sources and headers with the ``/* ... */`` comments removed.

    Comments are where the generator writes design-specific figures (the accuracy of
    the discrete update at the design's initial state, in ``mascot_agent.h``); they
    never change what is compiled.
    """
    data = Path(path).read_bytes()
    if Path(path).suffix in (".c", ".h"):
        data = _COMMENT.sub(b" ", data)
    return data


_COMMENT = re.compile(rb"/\*.*?\*/", re.DOTALL)


def structure_hash(out_dir: Path, files: list[str]) -> str:
    """sha256 of the code of ``files`` (:func:`code_text`), leaving out :data:`RUNTIME_FILES`."""
    kept = {f: hashlib.sha256(code_text(Path(out_dir) / f)).hexdigest() for f in sorted(files)
            if f not in RUNTIME_FILES}
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()


def versions_line() -> str:
    from mascot.kernel.version import __version__

    return f"mascot {__version__} ({naming.GENERATOR_VERSION}, CasADi {ca.__version__})"


def check_out_dir(out_dir: Path, force: bool, key: str = "-o") -> None:
    """Refuse a path that is a file, a non-empty folder without ``force``, or a folder holding a symbolic link.

    Every generated file (and what ``make`` builds: ``build/lib``, ``target/build``, the
    FMUs' ``binaries``) goes below ``out_dir``; a link anywhere in its tree would send a
    write outside it, so one is refused, with or without ``force``
    (:func:`mascot.kernel.files.check_output_folder`; the builds check again right
    before ``make`` runs).
    """
    check_output_folder(out_dir, option=key, force=force)


def _write_all(out_dir: Path, contents: dict[str, bytes], key: str = "-o", *, replace: bool) -> None:
    """Write each file of ``contents`` (name -> bytes) into ``out_dir``, atomically and never through a link.

    ``replace=False``: a file that appeared in ``out_dir`` since :func:`check_out_dir` is
    kept and the write refused (a :class:`UsageError`).
    """
    for name, data in contents.items():
        try:
            write_file(out_dir / name, data, option=key, replace=replace)
        except OSError as exc:
            raise UsageError(f"cannot write {out_dir / name}: {exc.strerror or exc}", option=key) from None


def _register(spec: CodegenSpec) -> FunctionRegistry:
    reg = FunctionRegistry(spec.prefix)
    for cs in spec.controllers:
        file = naming.ctrl_file(cs.index)
        reg.register_function(file, cs.name, cs.controller.function)
        reg.register_function(file, cs.name + "_init", cs.controller.init)
        reg.register(file, cs.name + "_step", *update_expressions(cs.controller.function))
    for ps in spec.plants:
        reg.register_function(naming.MODEL_FILE, ps.name, ps.function)
    reg.register_function(naming.MODEL_FILE, naming.leader_name(spec.prefix), spec.leader)
    for cs in spec.controllers:  # the simulator's z1 signal (-s z1), (16)
        reg.register_function(naming.MODEL_FILE, naming.consensus_name(spec.prefix, cs.index), cs.controller.consensus)
    register_jacobians(reg, spec)
    return reg


def _template(name: str, subs: dict[str, str]) -> str:
    text = resources.files("mascot.codegen").joinpath("templates", name).read_text(encoding="utf-8")
    for k, v in subs.items():
        text = text.replace(f"@@{k}@@", v)
    return text


def _update_info(spec: CodegenSpec, step: float) -> dict[int, dict]:
    info = {}
    for cs in spec.controllers:
        f = cs.controller.function
        rate = internal_rate(f, operating_point(spec, cs))
        acc = update_accuracy(f, random_inputs(spec, cs, 64, seed=1), step)
        info[cs.index] = {"rate": rate, "h_max": RK4_STABILITY / rate if rate > 0 else None,
                          "h": step, "accuracy": acc}
    return info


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
    reg = _register(spec)
    with tempfile.TemporaryDirectory(prefix="mascot-codegen-") as tmp:  # CasADi writes here, then copied safely
        sizes = reg.generate(Path(tmp), real, double=(naming.MODEL_FILE,))
        generated = {f"{f}.{e}": (Path(tmp) / f"{f}.{e}").read_bytes() for f in reg.files for e in ("c", "h")}
    sim = design.simulation
    from mascot.simulate.sampling import output_step_for

    output_step = output_step_for(sim.t_final, sim.step)
    info = _update_info(spec, sim.step)
    versions = versions_line()
    ctrl_src = " ".join(f"{naming.ctrl_file(cs.index)}.c" for cs in spec.controllers)
    subs = {"DESIGN": naming.c_identifier(spec.design), "GENERATOR": naming.GENERATOR_VERSION, "REAL": real,
            "CTRL_SRC": ctrl_src}
    texts = {
        naming.AGENT_HEADER: agent_header(spec, sizes, info, real, versions),
        naming.AGENT_SOURCE: agent_source(spec, versions, design.graph.adjacency, design.graph.pinning, real),
        naming.NETWORK_HEADER: network_header(spec, sizes, sim.step, sim.t_final, output_step),
        naming.INPUTS_HEADER: inputs_header(spec, design),
        naming.EXAMPLE_SOURCE: example_source(spec, design, sim.step, real),
        naming.SIM_SOURCE: _template("mascot_sim.c", {}),
        "mascot_dopri.h": _template("mascot_dopri.h", {}),
        "mascot_ros.h": _template("mascot_ros.h", {}),
        "Makefile": _template("Makefile.in", subs),
        "CMakeLists.txt": _template("CMakeLists.txt.in", subs),
    }
    _write_all(out_dir, {**generated, **{name: text.encode("utf-8") for name, text in texts.items()}}, replace=force)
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
    _write_all(out_dir, {naming.MANIFEST: (json.dumps(manifest, indent=1, allow_nan=False, default=str) + "\n")
                         .encode("utf-8")}, replace=force)
    return Generated(out_dir, spec, tuple([*files, naming.MANIFEST]), sizes, manifest, real, force)
