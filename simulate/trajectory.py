"""The result of a simulation and its file layout (``trajectory.npz``).

Layout (written by :func:`save_npz`, and by any other backend, e.g. the C one): a zip
of ``.npy`` files in NPY format 1.0, float64 little-endian (the signals may be float32,
``precision = "float32"``: ``mascot simulate`` stores them so unless ``--full-trajectory``;
t is always float64), C order, in this order
(:func:`save_npz` writes them uncompressed, with zip64 entries and the fixed timestamp
1980-01-01 so that equal results give equal bytes; any zip numpy reads is accepted):

=========  ================  ===========================================================
entry      dtype, shape      content
=========  ================  ===========================================================
t.npy      <f8, (K,)         sample times, s, t[k] = k * output_step
w.npy      <f8|<f4, (K, size) closed-loop state w (agent layout: meta["layout"] if given)
y.npy      <f8|<f4, (K, N, m) outputs y_i = x_i^1
yd.npy     <f8|<f4, (K, m)   leader output y^d(t)
z1.npy     <f8|<f4, (K, N, m) consensus errors z_i^1 of (16)
u.npy      <f8|<f4, (K, N, s) control inputs u_i
meta.npy   |u1, (B,)         UTF-8 bytes of one JSON object (no pickle anywhere)
=========  ================  ===========================================================

The JSON object holds ``"format": "mascot-trajectory"``, ``"version": 1`` and
``"result"``: ``{"method", "step", "output_step", "steps", "diverged", "diverged_at",
"diverged_agent", "interrupted", "wall_time", "message"}`` (the scalar fields of
:class:`SimulationResult`; a missing key takes the dataclass default, ``diverged``
False, ``method`` "unknown"), ``"precision"`` (``"float64"`` or ``"float32"``) beside the
caller's own keys (design, variant, ...). ``np.load`` reads the file; :func:`load_npz`
also checks it and returns float64 arrays.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mascot.kernel.errors import DesignError
from mascot.kernel.files import atomic_file

__all__ = ["SimulationResult", "save_npz", "load_npz", "json_safe", "sample_chunks", "DEFAULT_OUTPUT_STEP", "FORMAT",
           "VERSION"]

#: Default spacing of the output grid, s (the step itself when the step is longer).
DEFAULT_OUTPUT_STEP = 1e-3
FORMAT, VERSION = "mascot-trajectory", 1
_ARRAYS = ("t", "w", "y", "yd", "z1", "u")
_PRECISION = {"float64": "<f8", "float32": "<f4"}
_SCALARS = ("method", "step", "output_step", "steps", "diverged", "diverged_at", "diverged_agent",
            "interrupted", "wall_time", "message")


@dataclass(frozen=True)
class SimulationResult:
    """Samples of one closed-loop run on the output grid.

    Attributes
    ----------
    t : ndarray (K,)
        Sample times, t[k] = k * output_step.
    w : ndarray (K, size)
        The closed-loop state (layout: ``ClosedLoop.layout``).
    y, z1 : ndarray (K, N, m)
        Outputs y_i = x_i^1 and consensus errors z_i^1 of (16).
    yd : ndarray (K, m)
        The leader's output y^d(t).
    u : ndarray (K, N, s)
        Control inputs u_i.
    diverged : bool
        A sample was not finite or beyond the state limit, or the solver failed.
    diverged_at : float or None
        Time of the first bad sample (for a solver failure: the first output time not
        reached). ``t[-1]`` is the last good sample.
    diverged_agent : int or None
        The agent (1-based) whose state holds the first bad component, if one does
        (for a solver failure: the largest |w| component when the solver stopped).
    method : str
    step : float
        The RK4 step (cvodes/bdf: the output step; their steps are adaptive).
    steps : int
        Integration steps taken (RK4: every step of the chunks run; cvodes/bdf: the
        solver's own steps).
    wall_time : float
        Seconds spent integrating and evaluating the signals.
    interrupted : bool
        Stopped by Ctrl-C; the result holds the samples before it.
    output_step : float
    message : str
        Why the run stopped early; empty otherwise.
    evaluations : int or None
        Right-hand side evaluations, when the backend counts them (RK4: 4 per step; the
        compiled simulator: its own count); None otherwise.
    counts : dict
        The compiled Rosenbrock method's further counts (``jacobians``, ``factorizations``,
        ``rejected``, ``jacobian_nonzeros``, ``lu_nonzeros``); empty otherwise.
    audit_samples : tuple or None
        A run that records w only where the Lyapunov audit evaluates it (a compiled run without
        its states, ``simulate_c(states_every=k)``): (t, w, (k, K)), the samples 0, k, 2k, ... and
        the last of the run's K, as :func:`mascot.simulate.lyapunov_audit.thin_for_audit` gives
        them; None otherwise (not written to ``trajectory.npz``).
    """

    t: np.ndarray
    w: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    z1: np.ndarray
    u: np.ndarray
    diverged: bool
    diverged_at: float | None
    diverged_agent: int | None
    method: str
    step: float
    steps: int
    wall_time: float
    interrupted: bool = False
    output_step: float = DEFAULT_OUTPUT_STEP
    message: str = ""
    evaluations: int | None = None
    counts: dict = field(default_factory=dict)
    audit_samples: tuple | None = None

    def scalars(self) -> dict:
        """The scalar fields as JSON-ready values (the ``"result"`` object of the layout)."""
        return json_safe({k: getattr(self, k) for k in _SCALARS})


#: Bytes one chunk of a streamed pass over a run's samples holds per array (:func:`sample_chunks`).
CHUNK_BYTES = 1 << 24


def sample_chunks(*arrays, budget: int = CHUNK_BYTES) -> Iterator[slice]:
    """Consecutive slices of the samples (rows) of ``arrays``, each at most ``budget`` bytes of float64 of any of them.

    The chunking of every streamed pass over a run (metrics, ``trajectory.npz``, the
    figures' samples): the arrays may be numpy arrays or file-backed blocks of a compiled
    run (:class:`mascot.simulate.compiled.raw_trajectory.RawBlock`), whose reads the slices
    then align to (``chunk_rows``), so that a pass reads each chunk of the file once.

    >>> [(s.start, s.stop) for s in sample_chunks(np.zeros((5, 2)), budget=32)]
    [(0, 2), (2, 4), (4, 5)]
    """
    rows = len(arrays[0])
    if any(len(arr) != rows for arr in arrays):
        raise ValueError(f"sample_chunks: arrays of {sorted({len(arr) for arr in arrays})} samples")
    aligned = [int(arr.chunk_rows) for arr in arrays if getattr(arr, "chunk_rows", None)]
    # a file's chunk holds whole records, so its rows are within the budget for any block of it
    step = aligned[0] if aligned else min(
        max(1, int(budget) // (8 * max(1, int(np.prod(arr.shape[1:], dtype=np.int64))))) for arr in arrays)
    for a in range(0, rows, step):
        yield slice(a, min(a + step, rows))


def json_safe(value):
    """``value`` with numpy scalars/arrays as Python values and NaN/±Inf as ``None`` (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def save_npz(result: SimulationResult, path: str | Path, meta: dict | None = None, *, option: str = "-o",
             precision: str = "float64", replace: bool = True) -> Path:
    """Write ``result`` and ``meta`` (JSON-serialisable) in the layout above.

    ``precision`` ``"float32"`` stores w, y, yd, z1 and u as float32 (half the bytes, about
    7 significant digits; t stays float64); ``"float64"`` (default) stores them exactly.

    The same inputs give the same bytes (fixed zip timestamps, no pickle); the file
    is written to a new temporary file beside ``path`` first and then renamed over it
    (:func:`mascot.kernel.files.atomic_file`); a ``path`` that is a symbolic link is a
    :class:`~mascot.kernel.errors.UsageError` naming ``option``, and so is (``replace=False``)
    a file that is at ``path`` when the write completes. NaN/Inf in ``meta`` are stored as
    ``null``.
    """
    meta = dict(meta or {})
    clash = {"format", "version", "result", "precision"} & meta.keys()
    if clash:
        raise ValueError(f"meta keys {sorted(clash)} are reserved")
    if precision not in _PRECISION:
        raise ValueError(f"precision must be one of {', '.join(_PRECISION)}; found {precision!r}")
    doc = json_safe({"format": FORMAT, "version": VERSION, "result": result.scalars(), "precision": precision,
                     **meta})
    blob = np.frombuffer(json.dumps(doc, ensure_ascii=False, sort_keys=True, allow_nan=False).encode(), np.uint8)
    path = Path(path)
    with atomic_file(path, option=option, replace=replace) as f, zipfile.ZipFile(f, "w", zipfile.ZIP_STORED) as zf:
        for name, arr, dtype in [*((n, getattr(result, n), "<f8" if n == "t" else _PRECISION[precision])
                                   for n in _ARRAYS), ("meta", blob, "|u1")]:
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=True) as fh:
                _write_npy(fh, arr if hasattr(arr, "shape") else np.asarray(arr), np.dtype(dtype))
    return path


def _write_npy(fh, arr, dtype: np.dtype) -> None:
    """``arr`` as NPY 1.0 of ``dtype``, converted by chunks of rows (:func:`sample_chunks`): never a second full
    copy, and a file-backed block of a compiled run is read chunk by chunk.

    The bytes equal ``np.lib.format.write_array(fh, np.asarray(arr).astype(dtype))``.
    """
    shape = tuple(arr.shape)
    header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(fh, header)
    if int(np.prod(shape, dtype=np.int64)) == 0:
        return
    if not shape:  # a 0-d array
        fh.write(np.asarray(arr, dtype=dtype).tobytes())
        return
    for part in sample_chunks(arr):
        fh.write(np.ascontiguousarray(arr[part], dtype=dtype).tobytes())


def load_npz(path: str | Path) -> tuple[SimulationResult, dict]:
    """Read a file of the layout above; return the result and the whole JSON object.

    Raises
    ------
    DesignError
        Unreadable file, missing entries, inconsistent shapes or bad metadata.
    """
    source = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [n for n in (*_ARRAYS, "meta") if n not in z.files]
            if missing:
                raise DesignError(f"missing entries {', '.join(missing)}", source=source)
            arrays = {n: np.asarray(z[n], dtype=float) for n in _ARRAYS}
            doc = json.loads(bytes(np.asarray(z["meta"], dtype=np.uint8)).decode("utf-8"))
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        if isinstance(exc, DesignError):
            raise
        raise DesignError(f"cannot read trajectory: {exc}", source=source) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise DesignError(f"meta is not a {FORMAT} object", source=source)
    K = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
    y = arrays["y"]
    expect = {"t": 1, "w": 2, "y": 3, "yd": 2, "z1": 3, "u": 3}
    for n, nd in expect.items():
        a = arrays[n]
        if a.ndim != nd or a.shape[0] != K:
            raise DesignError(f"{n} has shape {a.shape}, expected {nd} dimensions and {K} samples", source=source)
    if arrays["z1"].shape != y.shape or arrays["yd"].shape[1] != y.shape[2] or arrays["u"].shape[1] != y.shape[1]:
        raise DesignError("y, yd, z1, u disagree on N or m", source=source)
    defaults = {"method": "unknown", "step": float("nan"), "output_step": DEFAULT_OUTPUT_STEP, "steps": 0,
                "diverged": False, "diverged_at": None, "diverged_agent": None, "interrupted": False,
                "wall_time": float("nan"), "message": ""}
    scal = {**defaults, **{k: v for k, v in dict(doc.get("result") or {}).items() if k in defaults}}
    return SimulationResult(**arrays, **scal), doc
