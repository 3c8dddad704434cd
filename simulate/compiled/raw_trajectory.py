"""The raw trajectory file that ``mascot_sim`` writes, and its reader.

Layout (versions 1-3; ``templates/simulator.c`` and docs/codegen.md): a header
(magic ``MASCOTTR``, version, nw, samples, step, output step, steps, status, record
length, state limit; version 3 adds the record's blocks as bits), then per sample the
record t, followed by the blocks it holds (:data:`SIGNALS`: w, u, y, y^d, z¹).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mascot.codegen import naming
from mascot.kernel.errors import DesignError

__all__ = ["RawRun", "read_raw", "SIGNALS", "DEFAULT_SIGNALS", "STATUS"]


_HEADER = struct.Struct("<8sIIQddQiId")
_SIGNALS_FIELD = struct.Struct("<II")  # version 3: the record's blocks (bits), reserved
#: The blocks a record can hold (``mascot_sim -s``), in the order they are written, with their bits.
SIGNALS = {"w": 1, "u": 2, "y": 4, "yd": 8, "z1": 16}
#: The default record (versions 1 and 2 of the file always held these).
DEFAULT_SIGNALS = ("w", "u")
#: Status codes of the raw file.
STATUS = {0: "done", 1: "stopped at a bad sample", 2: "stopped by a signal", 3: "evaluation error",
          -1: "still running or killed"}


@dataclass(frozen=True)
class RawRun:
    """A raw trajectory: sample times t (K,), states w (K, nw), status, steps, step, output step, RHS evaluations,
    and the controls u (K, N s) at the samples.

    ``counts``: what the simulator printed on exit besides ``evals`` (the Rosenbrock methods:
    ``jacobians``, ``factorizations``, ``rejected``, ``jacobian_nonzeros``, ``lu_nonzeros``).
    ``y`` (K, N m), ``yd`` (K, m), ``z1`` (K, N m): the signals of a run with ``signals``
    naming them; ``w`` or ``u`` is None when the record does not hold it. ``bad``: (component,
    value) of the sample a run stopped at (status 1), as the simulator reports it."""

    t: np.ndarray
    w: np.ndarray | None
    status: int
    steps: int
    step: float
    output_step: float
    evals: int | None = None
    u: np.ndarray | None = None
    counts: dict = field(default_factory=dict)
    y: np.ndarray | None = None
    yd: np.ndarray | None = None
    z1: np.ndarray | None = None
    bad: tuple[int, float] | None = None


def _signal_names(bits: int) -> tuple[str, ...]:
    return tuple(name for name, bit in SIGNALS.items() if bits & bit)


def read_raw(path: Path, *, N: int | None = None, m: int | None = None) -> RawRun:
    """Read a ``mascot_sim`` output file (complete records only, whatever the header's count).

    One read into one float64 array; the blocks are views of it (no copies), except that
    beside ``w`` the other blocks are copied, so that dropping ``w`` frees the whole
    buffer.

    Parameters
    ----------
    path : path
        The file (versions 1-3 of the layout in ``templates/simulator.c``).
    N, m : int, optional
        Agents and output dimension: needed only to split a record that holds y, yd or
        z1 (the header gives nw, not N and m).

    Returns
    -------
    RawRun
        Its ``w``, ``u``, ``y``, ``yd``, ``z1``: the blocks the record holds, else None.

    Raises
    ------
    DesignError
        Not a raw trajectory, a truncated header, or a record that does not split into
        its blocks.
    """
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(_HEADER.size + _SIGNALS_FIELD.size)
        if len(head) < _HEADER.size:
            raise DesignError("truncated raw trajectory (no header)", source=str(path))
        magic, version, nw, samples, step, output_step, steps, status, record, _limit = _HEADER.unpack_from(head)
        if magic != naming.RAW_MAGIC or version not in (1, 2, 3) or record < 1 or \
                (version == 1 and record != nw + 1):
            raise DesignError(f"not a mascot raw trajectory (magic {magic!r}, version {version})", source=str(path))
        if version == 3:
            if len(head) < _HEADER.size + _SIGNALS_FIELD.size:
                raise DesignError("truncated raw trajectory (no header)", source=str(path))
            bits, _ = _SIGNALS_FIELD.unpack_from(head, _HEADER.size)
            names = _signal_names(bits)
        else:
            names = ("w",) if version == 1 else DEFAULT_SIGNALS
        f.seek(_HEADER.size + (_SIGNALS_FIELD.size if version == 3 else 0))
        body = np.fromfile(f, dtype="<f8")
    K = body.size // record
    if status != -1:
        K = min(K, samples)
    rec = body[:K * record].reshape(K, record)
    nu = record - 1 - nw if names == DEFAULT_SIGNALS else None
    sizes = {"w": nw, "u": nu, "yd": m}
    if N is not None and m is not None:
        sizes.update(y=N * m, z1=N * m)
        if nu is None and "u" in names:
            sizes["u"] = record - 1 - sum(sizes[n] for n in names if n != "u")
    if any(sizes.get(n) is None for n in names) or 1 + sum(sizes[n] for n in names) != record:
        raise DesignError(f"a record of {record} values does not hold {', '.join(names)} for nw = {nw}"
                          + ("" if N is None else f", N = {N}, m = {m}"), source=str(path))
    blocks, at = {}, 1
    keep = "w" in names  # then copy the small blocks: freeing w frees the buffer
    for name in names:
        view = rec[:, at:at + sizes[name]]
        blocks[name] = view.copy() if keep and name != "w" else view
        at += sizes[name]
    t = rec[:, 0].copy() if keep else rec[:, 0]
    return RawRun(t, blocks.get("w"), int(status), int(steps), float(step), float(output_step), None, blocks.get("u"),
                  y=blocks.get("y"), yd=blocks.get("yd"), z1=blocks.get("z1"))
