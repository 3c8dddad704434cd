"""CasADi Functions evaluated over many samples in compiled C instead of CasADi's virtual machine.

The Lyapunov audit and the bounded-signal checks map one SX Function over every sample of a
run (``Function.map``). On the paper example's 20,001 samples the audit's Function (about
5,200 instructions) takes 1.09 s in the virtual machine and 0.50 s compiled (gcc -O1, the same
values). :func:`mapped` compiles a Function when its work (samples × instructions) is above
:data:`COMPILE_WORK`, it is small enough to compile quickly (:data:`MAX_INSTRUCTIONS`) and a C compiler is found: CasADi's CodeGenerator writes its C, the
shared library is built once into the cache folder (``functions/<name>-<key>.so``, keyed by
the C text, the compiler, the flags and CasADi's version).
Below the threshold, without a compiler, or when the build fails, it is the virtual machine's
``map``: the answer is the same either way, only its cost differs.

The library also holds a loop over the samples (:data:`_BATCH`), called through ctypes on the
numpy arrays themselves. Handing the arrays to CasADi instead (``casadi.external(...).map(K)``)
costs more than the arithmetic: CasADi converts a numpy array to its DM element by element,
0.29 s for the 144 × 20,001 states of the paper example (about 100 ns a value, measured with
CasADi 3.8.2 for C- and Fortran-ordered arrays alike), and ``map(20001)`` itself takes 0.15 s to
build; the audit's Function evaluates in about 0.05 s of that.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

__all__ = ["mapped", "COMPILE_WORK", "MAX_INSTRUCTIONS", "FUNCTION_CFLAGS"]

#: Samples × instructions from which a mapped Function is compiled (the paper example's audit: 1e8).
COMPILE_WORK = 2e7
#: Functions above this many instructions stay in the virtual machine: their C would take gcc minutes (the audit
#: of the 1000-agent ring, about 1.3e6 instructions, is tens of MB of C; the paper example's 5,170 compile in 1 s).
MAX_INSTRUCTIONS = 50_000
#: No fused multiply-add, so that the compiled values are those of the virtual machine's operations.
FUNCTION_CFLAGS = ("-O1", "-fPIC", "-shared", "-ffp-contract=off")


#: The loop over samples appended to a Function's generated C: sample k's inputs at ``in[j] + k * in_step[j]``
#: (``in_step[j]`` 0 for an input shared by every sample), its outputs at ``out[j] + k * n_out[j]``.
_BATCH = """
#include <stdlib.h>
CASADI_SYMBOL_EXPORT int mascot_batch(casadi_int K, const casadi_real* const* in, const casadi_int* in_step,
                                      casadi_real* const* out, const casadi_int* n_out) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, k, j;
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
  int flag = 0;
  NAME_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = malloc((sz_arg + 1) * sizeof *arg);
  res = malloc((sz_res + 1) * sizeof *res);
  iw = malloc((sz_iw + 1) * sizeof *iw);
  w = malloc((sz_w + 1) * sizeof *w);
  if (!arg || !res || !iw || !w) flag = -1;
  for (k = 0; k < K && !flag; ++k) {
    for (j = 0; j < N_IN; ++j) arg[j] = in[j] + k * in_step[j];
    for (j = 0; j < N_OUT; ++j) res[j] = out[j] + k * n_out[j];
    flag = NAME(arg, res, iw, w, 0);
  }
  free(arg); free(res); free(iw); free(w);
  return flag;
}
"""


class _Batched:
    """``fun.map(samples)`` by the compiled loop of a library: numpy arrays in, numpy arrays out.

    Called as the mapped Function is: input j of shape (n_j, samples), or (n_j, 1) for one value
    every sample takes; returns output j of shape (m_j, samples), alone when there is one.
    """

    def __init__(self, lib: Path, samples: int, n_in: list[int], n_out: list[int]) -> None:
        import ctypes

        self._lib = ctypes.CDLL(str(lib))
        self._fn = self._lib.mascot_batch
        self._fn.restype = ctypes.c_int
        self.samples, self.n_in, self.n_out = int(samples), n_in, n_out

    def __call__(self, *args):
        import ctypes

        import numpy as np

        K = self.samples
        if len(args) != len(self.n_in):
            raise ValueError(f"mapped: {len(self.n_in)} inputs expected; found {len(args)}")
        ins, steps = [], []
        for j, (a, n) in enumerate(zip(args, self.n_in)):
            a = np.asarray(a, dtype=float)
            a = a.reshape(n, 1) if a.ndim < 2 and a.size == n else a  # one value of the input (a vector)
            if a.shape not in ((n, K), (n, 1)):
                raise ValueError(f"mapped: input {j} must have shape ({n}, {K}) or ({n}, 1); found {a.shape}")
            ins.append(np.ascontiguousarray(a.T))  # sample k's values contiguous (the transpose of w.T: w itself)
            steps.append(n if a.shape[1] == K and K > 1 else 0)
        outs = [np.empty((K, m)) for m in self.n_out]
        dp = ctypes.POINTER(ctypes.c_double)
        ll = ctypes.c_longlong
        flag = self._fn(ll(K), (dp * len(ins))(*[x.ctypes.data_as(dp) for x in ins]), (ll * len(steps))(*steps),
                        (dp * len(outs))(*[x.ctypes.data_as(dp) for x in outs]), (ll * len(outs))(*self.n_out))
        if flag:
            raise RuntimeError(f"mapped: the compiled Function returned {flag}")
        res = [x.T for x in outs]
        return res[0] if len(res) == 1 else tuple(res)


def _dense_columns(fun):
    """``fun`` with dense column-vector outputs (an SX Function; structural zeros become stored zeros), or None
    when an input or output is not a column vector or an input not dense."""
    import casadi as ca

    if any(fun.size2_in(j) != 1 or not fun.sparsity_in(j).is_dense() for j in range(fun.n_in())):
        return None
    if any(fun.size2_out(j) != 1 for j in range(fun.n_out())):
        return None
    if all(fun.sparsity_out(j).is_dense() for j in range(fun.n_out())):
        return fun
    ins = fun.sx_in()
    return ca.Function(fun.name(), ins, [ca.densify(o) for o in fun.call(ins)],
                       fun.name_in(), fun.name_out())


def _library(fun) -> Path | None:
    """The cached shared library of ``fun`` with :data:`_BATCH` (built if missing), or None when it cannot be built."""
    import casadi as ca

    from mascot.codegen.toolchain import compiler
    from mascot.kernel.result_cache import cache_root

    cc = compiler()
    if cc is None:
        return None
    cg = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
    cg.add(fun)
    text = cg.dump() + _BATCH.replace("NAME", fun.name()).replace("N_IN", str(fun.n_in())).replace(
        "N_OUT", str(fun.n_out()))
    key = hashlib.sha256("\n".join([text, cc, " ".join(FUNCTION_CFLAGS), ca.__version__]).encode()).hexdigest()
    folder = cache_root() / "functions"
    lib = folder / f"{fun.name()}-{key[:24]}.so"
    if lib.is_file():
        return lib
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix=".build-", dir=folder) as tmp:
            src = Path(tmp) / f"{fun.name()}.c"
            src.write_text(text)
            built = Path(tmp) / lib.name
            p = subprocess.run([*cc.split(), *FUNCTION_CFLAGS, str(src), "-o", str(built), "-lm"], capture_output=True,
                               timeout=600)
            if p.returncode != 0:
                return None
            os.replace(built, lib)  # atomic: a concurrent build of the same text writes the same library
    except (OSError, subprocess.TimeoutExpired):
        return None
    return lib


def mapped(fun, samples: int, *, work: float = COMPILE_WORK):
    """``fun.map(samples)``, evaluated by compiled C when samples × instructions ≥ ``work`` and the Function has at
    most :data:`MAX_INSTRUCTIONS` instructions (module notes).

    Parameters
    ----------
    fun : casadi.Function
        An SX Function (``n_instructions`` is its size).
    samples : int
    work : float, optional
        The threshold (default :data:`COMPILE_WORK`).

    Returns
    -------
    callable
        Called as ``fun.map(samples)`` is (input j of shape (n_j, samples) or (n_j, 1)), with the same
        values: compiled, numpy arrays (output j of shape (m_j, samples)); else ``fun.map(samples)``
        itself (DM outputs). Either gives numpy arrays through ``np.asarray``.
    """
    try:
        size = int(fun.n_instructions())
    except RuntimeError:  # an MX Function: not worth compiling here
        size = 0
    if samples * size >= work and size <= MAX_INSTRUCTIONS:
        dense = _dense_columns(fun)
        lib = None if dense is None else _library(dense)
        if lib is not None:
            return _Batched(lib, samples, [dense.nnz_in(j) for j in range(dense.n_in())],
                            [dense.nnz_out(j) for j in range(dense.n_out())])
    return fun.map(samples)
