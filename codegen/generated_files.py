"""Generated files: their code without comments, the generator's versions line, safe writes, templates.

Every generated file is written through :func:`mascot.kernel.files.write_file` (CasADi's
into a private temporary folder first): a temporary file beside it renamed into place,
never through a link; :func:`check_out_dir` refuses an output folder holding a symbolic
link anywhere below it. :func:`template_text` reads a C template of any package's
``templates/`` folder and fills its ``@@NAME@@`` fields.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import casadi as ca

from mascot.kernel.errors import UsageError
from mascot.kernel.files import check_output_folder, write_file
from . import naming

__all__ = ["code_text", "versions_line", "check_out_dir", "write_files", "template_text"]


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


def versions_line() -> str:
    """``mascot <version> (<generator>, CasADi <version>)``: the line every generated file cites."""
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


def write_files(out_dir: Path, contents: dict[str, bytes], key: str = "-o", *, replace: bool) -> None:
    """Write each file of ``contents`` (name -> bytes) into ``out_dir``, atomically and never through a link.

    ``replace=False``: a file that appeared in ``out_dir`` since :func:`check_out_dir` is
    kept and the write refused (a :class:`UsageError`).
    """
    for name, data in contents.items():
        try:
            write_file(out_dir / name, data, option=key, replace=replace)
        except OSError as exc:
            raise UsageError(f"cannot write {out_dir / name}: {exc.strerror or exc}", option=key) from None


def template_text(package: str, names: str | tuple[str, ...], subs: dict[str, str] | None = None) -> str:
    """The C template ``names`` of ``package``'s ``templates/`` folder, ``@@KEY@@`` replaced by ``subs[KEY]``.

    ``names`` may be several files: their texts are joined in order (one generated file
    kept in several templates, each named after what it holds).
    """
    folder = resources.files(package).joinpath("templates")
    text = "".join(folder.joinpath(n).read_text(encoding="utf-8") for n in ((names,) if isinstance(names, str)
                                                                              else names))
    for k, v in (subs or {}).items():
        text = text.replace(f"@@{k}@@", v)
    return text
