"""Reading a design file: TOML -> validated structure -> resolved :class:`Design`.

:func:`load_design` is the one entry point. It never evaluates text from the file:
expressions go through the whitelisting parser of :mod:`mascot.design.expressions`.
Errors are :class:`~mascot.kernel.errors.DesignError` naming the file and the key path.
"""

from __future__ import annotations

import hashlib
import sys
import tomllib
from importlib import resources
from pathlib import Path

from mascot.kernel.errors import DesignError
from mascot.kernel.files import read_regular_file
from .resolved import Design
from .resolver import Resolver
from .schema import validate_document
from .size_limits import (MAX_AGENTS, MAX_DIM, MAX_FILE_BYTES, MAX_OBSERVER_ORDER, MAX_ORDER, MAX_RULES, MAX_STATE,
                          MAX_STEPS)
from .values import printable

__all__ = ["load_design", "loads_design", "DEFAULT_DESIGN", "MAX_FILE_BYTES", "MAX_AGENTS", "MAX_ORDER", "MAX_DIM",
           "MAX_OBSERVER_ORDER", "MAX_RULES", "MAX_STATE", "MAX_STEPS", "default_design_text"]

#: The embedded default design: the paper's Section IV example.
DEFAULT_DESIGN = "jin2023_uav.toml"

def default_design_text() -> str:
    """The text of the embedded default design (``examples/jin2023_uav.toml``)."""
    return resources.files("mascot.design.data").joinpath(DEFAULT_DESIGN).read_text(encoding="utf-8")


def load_design(path: str | Path | None = None) -> Design:
    """Load and resolve a design file.

    Parameters
    ----------
    path : str or Path, optional
        The TOML file. ``None`` loads the embedded paper example.

    Returns
    -------
    Design

    Raises
    ------
    DesignError
        Missing, unreadable, non-UTF-8, non-TOML or invalid files.
    """
    if path is None:
        return loads_design(default_design_text(), source=f"<embedded: {DEFAULT_DESIGN}>")
    source = printable(str(path))
    # regular files only (a FIFO or a device never blocks the read), bounded by the limit
    data = read_regular_file(path, limit=MAX_FILE_BYTES, expected="a design file (.toml)", source=source)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
                          source=source) from None
    return loads_design(text, source=source)


def loads_design(text: str, source: str = "<string>") -> Design:
    """Resolve a design from its TOML text; see :func:`load_design`."""
    try:
        if text.startswith("\ufeff"):
            raise DesignError("not valid TOML: the file starts with a byte-order mark (save it as UTF-8 without BOM)")
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"not valid TOML: {exc}") from None
        except RecursionError:
            raise DesignError("not valid TOML: nested too deeply") from None
        except ValueError:  # an integer beyond Python's int_max_str_digits
            limit = sys.get_int_max_str_digits()
            raise DesignError(f"not valid TOML: an integer has more than {limit} digits") from None
        if not document:
            raise DesignError("empty design: expected at least name, [system], [graph], [leader], [controller] "
                              "and [[agents]] (see docs/design-format.md)")
        model = validate_document(document)
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return Resolver(model, source, sha, text).design()
    except DesignError as exc:
        raise exc.with_source(source) from None


