"""The raw trajectory file that ``mascot_sim`` writes, and its reader.

Layout (versions 1-3; ``templates/simulator.c`` and docs/codegen.md): a header
(magic ``MASCOTTR``, version, nw, samples, step, output step, steps, status, record
length, state limit; version 3 adds the record's blocks as bits), then per sample the
record t, followed by the blocks it holds (:data:`SIGNALS`: w, u, y, y^d, z¹).
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mascot.codegen import naming
from mascot.kernel.errors import DesignError
from ..trajectory import CHUNK_BYTES

__all__ = ["RawRun", "RawBlock", "read_raw", "SIGNALS", "DEFAULT_SIGNALS", "STATUS"]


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
    value) of the sample a run stopped at (status 1), as the simulator reports it. ``states``: the
    run's ``OUT.bin.states`` (``mascot_sim -a EVERY``: w at sample 0, every EVERY-th and the last
    planned one), when it wrote one."""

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
    states: RawRun | None = None


def _signal_names(bits: int) -> tuple[str, ...]:
    return tuple(name for name, bit in SIGNALS.items() if bits & bit)


class _Records:
    """The records of a raw trajectory file, read in aligned chunks of :attr:`chunk_rows` rows; the last
    chunk read is kept, so that a pass taking several blocks of the same rows reads them once.
    ``owner``: what keeps the file (its temporary folder) for as long as the blocks live."""

    def __init__(self, path: Path, offset: int, record: int, rows: int, owner=None) -> None:
        self.path, self.offset, self.record, self.rows, self.owner = Path(path), offset, record, rows, owner
        self.chunk_rows = max(1, CHUNK_BYTES // (8 * record))
        self._last: tuple[int, np.ndarray] | None = None

    def chunk(self, j: int) -> np.ndarray:
        """Records ``j * chunk_rows`` up to the next chunk (or the last row), shape (rows, record)."""
        if self._last is not None and self._last[0] == j:
            return self._last[1]
        a, b = j * self.chunk_rows, min((j + 1) * self.chunk_rows, self.rows)
        with open(self.path, "rb") as f:
            f.seek(self.offset + 8 * a * self.record)
            buf = np.fromfile(f, dtype="<f8", count=(b - a) * self.record)
        if buf.size != (b - a) * self.record:
            raise DesignError(f"the raw trajectory ends before record {b}", source=str(self.path))
        self._last = (j, buf.reshape(b - a, self.record))
        return self._last[1]


class RawBlock:
    """One block of a raw trajectory's records (y, z¹, u, ...) as a read-only float64 array read on demand.

    What a signals-only run of ``mascot simulate`` returns instead of holding its samples:
    the 1000-agent ring over 20 s records 1.44 GB of u, y and z¹ per run, and every pass
    over them (metrics, ``trajectory.npz``, the figures' samples) reads the file by chunks
    of about :data:`CHUNK_BYTES` (:attr:`chunk_rows` rows; passes over the chunks of
    :func:`mascot.simulate.trajectory.sample_chunks` read each once). It has ``shape``,
    ``ndim``, ``dtype``, ``size`` and ``len``; ``block[a:b]`` (rows, any step) and
    ``block[k]`` read those rows, a tuple key reads its rows first; ``numpy.asarray(block)``
    reads every row (what code that is not chunked gets). Pickling sends the values, not the file.
    """

    dtype = np.dtype("<f8")

    def __init__(self, records: _Records, column: int, tail: tuple[int, ...], rows: int | None = None) -> None:
        self._records, self._column, self._tail = records, int(column), tuple(int(n) for n in tail)
        self._rows = records.rows if rows is None else int(rows)
        self._width = int(np.prod(self._tail, dtype=np.int64))

    @property
    def shape(self) -> tuple[int, ...]:
        return (self._rows, *self._tail)

    @property
    def ndim(self) -> int:
        return 1 + len(self._tail)

    @property
    def size(self) -> int:
        return self._rows * self._width

    @property
    def path(self) -> Path:
        """The raw trajectory file the block reads."""
        return self._records.path

    @property
    def chunk_rows(self) -> int:
        """Rows of one read of the file: slices aligned to multiples of it read each chunk once."""
        return self._records.chunk_rows

    def __len__(self) -> int:
        return self._rows

    def head(self, rows: int, tail: tuple[int, ...] | None = None) -> RawBlock:
        """The first ``rows`` rows (no read), each of shape ``tail`` (default this block's; the same values)."""
        tail = self._tail if tail is None else tuple(tail)
        if not 0 <= rows <= self._rows or int(np.prod(tail, dtype=np.int64)) != self._width:
            raise ValueError(f"head({rows}, {tail}) of a block of shape {self.shape}")
        return RawBlock(self._records, self._column, tail, rows)

    def _read(self, a: int, b: int) -> np.ndarray:
        out = np.empty((b - a, self._width))
        R = self._records.chunk_rows
        for j in range(a // R, (b - 1) // R + 1 if b > a else a // R):
            lo, hi = max(a, j * R), min(b, (j + 1) * R)
            rec = self._records.chunk(j)
            out[lo - a:hi - a] = rec[lo - j * R:hi - j * R, self._column:self._column + self._width]
        return out.reshape(b - a, *self._tail)

    def __getitem__(self, key):
        rows, rest = (key[0], key[1:]) if isinstance(key, tuple) and key else (key, ())
        if isinstance(rows, (int, np.integer)):
            k = int(rows) + (self._rows if rows < 0 else 0)
            if not 0 <= k < self._rows:
                raise IndexError(f"row {int(rows)} of {self._rows}")
            return self._read(k, k + 1)[(0, *rest)]
        if not isinstance(rows, slice):
            return np.asarray(self)[key]
        a, b, step = rows.indices(self._rows)
        got = np.asarray(self)[rows] if step < 0 else self._read(a, max(a, b))[::step]
        return got[(slice(None), *rest)] if rest else got

    def __array__(self, dtype=None, copy=None):
        whole = self._read(0, self._rows)
        return whole if dtype is None else whole.astype(dtype, copy=False)

    def __reduce__(self):
        return (np.asarray, (np.asarray(self),))

    def __repr__(self) -> str:
        return f"RawBlock(shape={self.shape}, file={self._records.path.name})"


def read_raw(path: Path, *, N: int | None = None, m: int | None = None, lazy: bool = False,
             owner=None) -> RawRun:
    """Read a ``mascot_sim`` output file (complete records only, whatever the header's count).

    One read into one float64 array; the blocks are views of it (no copies), except that
    beside ``w`` the other blocks are copied, so that dropping ``w`` frees the whole
    buffer. With ``lazy`` nothing but the header is read: t and every block are
    :class:`RawBlock` over the file (which must outlive them: ``owner``, e.g. its
    :class:`tempfile.TemporaryDirectory`, is kept alive by them).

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
        offset = _HEADER.size + (_SIGNALS_FIELD.size if version == 3 else 0)
        f.seek(offset)
        body = None if lazy else np.fromfile(f, dtype="<f8")
    K = (os.path.getsize(path) - offset) // 8 // record if lazy else body.size // record
    if status != -1:
        K = min(K, samples)
    nu = record - 1 - nw if names == DEFAULT_SIGNALS else None
    sizes = {"w": nw, "u": nu, "yd": m}
    if N is not None and m is not None:
        sizes.update(y=N * m, z1=N * m)
        if nu is None and "u" in names:
            sizes["u"] = record - 1 - sum(sizes[n] for n in names if n != "u")
    if any(sizes.get(n) is None for n in names) or 1 + sum(sizes[n] for n in names) != record:
        raise DesignError(f"a record of {record} values does not hold {', '.join(names)} for nw = {nw}"
                          + ("" if N is None else f", N = {N}, m = {m}"), source=str(path))
    if lazy:
        records = _Records(path, offset, record, K, owner)
        blocks, at = {}, 1
        for name in names:
            blocks[name] = RawBlock(records, at, (sizes[name],))
            at += sizes[name]
        return RawRun(RawBlock(records, 0, ()), blocks.get("w"), int(status), int(steps), float(step),
                      float(output_step), None, blocks.get("u"), y=blocks.get("y"), yd=blocks.get("yd"),
                      z1=blocks.get("z1"))
    rec = body[:K * record].reshape(K, record)
    blocks, at = {}, 1
    keep = "w" in names  # then copy the small blocks: freeing w frees the buffer
    for name in names:
        view = rec[:, at:at + sizes[name]]
        blocks[name] = view.copy() if keep and name != "w" else view
        at += sizes[name]
    t = rec[:, 0].copy() if keep else rec[:, 0]
    return RawRun(t, blocks.get("w"), int(status), int(steps), float(step), float(output_step), None, blocks.get("u"),
                  y=blocks.get("y"), yd=blocks.get("yd"), z1=blocks.get("z1"))
