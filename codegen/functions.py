"""CasADi C generation in one place: register (file, name, inputs, outputs), then generate.

:class:`FunctionRegistry` collects what goes into every generated file first
(:meth:`~FunctionRegistry.register`, :meth:`~FunctionRegistry.register_function`);
:meth:`~FunctionRegistry.generate` then builds each Function with ``{"cse": True}``
under its fixed name and writes one ``<file>.c`` + ``<file>.h`` per file with
``casadi.CodeGenerator`` (``with_header``, ``casadi_real`` double or float,
``casadi_int`` ``long long int``: both are ``#ifndef`` defaults, so ``-Dcasadi_int=int``
makes an embedded build); each ``.c`` is then finished by :func:`.ctext.finish_source`
(unused parameters, float literals and float libm calls for ``float``). Internal symbols of each file carry their own prefix
``<prefix>_<file stem>`` so that several files (and several designs) link together.

The work sizes come from the generated header's ``<name>_SZ_ARG/RES/IW/W`` macros,
never from Python's ``sz_w()`` (they can differ, casadi#3514).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from .ctext import finish_source

__all__ = ["WorkSize", "FunctionRegistry", "REALS"]

REALS = ("double", "float")
_SZ = re.compile(r"^#define\s+(\w+)_SZ_(ARG|RES|IW|W)\s+(\d+)\s*$", re.M)


@dataclass(frozen=True)
class WorkSize:
    """Work sizes of one generated Function, read from its header (``<name>_SZ_*``)."""

    arg: int
    res: int
    iw: int
    w: int


@dataclass
class _Entry:
    name: str
    inputs: list
    outputs: list
    in_names: list[str]
    out_names: list[str]


@dataclass
class FunctionRegistry:
    """Functions to generate, grouped by file (see the module docstring).

    Parameters
    ----------
    prefix : str
        The design's C prefix (:func:`.naming.prefix`); internal symbols of file
        ``mascot_ctrl1`` are prefixed ``<prefix>_ctrl1``.
    """

    prefix: str
    files: dict[str, list[_Entry]] = field(default_factory=dict)

    def register(self, file: str, name: str, inputs: list, outputs: list, in_names: list[str],
                 out_names: list[str]) -> None:
        """Register ``name: inputs -> outputs`` (SX symbols / expressions) for ``file``."""
        if any(e.name == name for entries in self.files.values() for e in entries):
            raise ValueError(f"codegen: function name {name!r} registered twice")
        if len(inputs) != len(in_names) or len(outputs) != len(out_names):
            raise ValueError(f"codegen: {name}: {len(inputs)} inputs / {len(in_names)} names, "
                             f"{len(outputs)} outputs / {len(out_names)} names")
        self.files.setdefault(file, []).append(_Entry(name, list(inputs), list(outputs), list(in_names),
                                                      list(out_names)))

    def register_function(self, file: str, name: str, fun: ca.Function) -> None:
        """Register an existing SX Function under ``name`` (re-traced on fresh symbols)."""
        ins = [ca.SX.sym(fun.name_in(k), fun.sparsity_in(k)) for k in range(fun.n_in())]
        outs = fun.call(ins)
        self.register(file, name, ins, outs, fun.name_in(), fun.name_out())

    def functions(self, file: str) -> list[ca.Function]:
        """The Functions of ``file``, built as they are generated."""
        return [ca.Function(e.name, e.inputs, e.outputs, e.in_names, e.out_names, {"cse": True})
                for e in self.files[file]]

    def generate(self, out_dir: Path, real: str = "double", double: tuple[str, ...] = ()) -> dict[str, WorkSize]:
        """Write every registered file into ``out_dir``; return the work sizes by Function name.

        ``real`` is the ``casadi_real`` of every file except those in ``double``.
        """
        if real not in REALS:
            raise ValueError(f"codegen: casadi_real must be one of {REALS}, found {real!r}")
        out_dir = Path(out_dir)
        sizes: dict[str, WorkSize] = {}
        for file in self.files:
            stem = file[len("mascot_"):] if file.startswith("mascot_") else file
            cg = ca.CodeGenerator(file, {"with_header": True,
                                         "casadi_real": "double" if file in double else real, "casadi_int": "long long int",
                                         "prefix": f"{self.prefix}_{stem}"})
            for f in self.functions(file):
                cg.add(f)
            cg.generate(str(out_dir) + "/")
            source = out_dir / f"{file}.c"  # strict-C99 clean, true single precision for float (.ctext)
            source.write_text(finish_source(source.read_text(), "double" if file in double else real))
            found: dict[str, dict[str, int]] = {}
            for name, kind, value in _SZ.findall((out_dir / f"{file}.h").read_text()):
                found.setdefault(name, {})[kind.lower()] = int(value)
            for e in self.files[file]:
                if set(found.get(e.name, {})) != {"arg", "res", "iw", "w"}:
                    raise RuntimeError(f"codegen: {file}.h lacks the SZ_* macros of {e.name}")
                sizes[e.name] = WorkSize(**found[e.name])
        return sizes
