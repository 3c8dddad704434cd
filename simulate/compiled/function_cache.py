"""CasADi Functions evaluated over many samples in compiled C instead of CasADi's virtual machine.

The Lyapunov audit and the bounded-signal checks map one SX Function over every sample of a
run (``Function.map``). On the paper example's 20,001 samples the audit's Function (about
5,200 instructions) takes 1.09 s in the virtual machine and 0.50 s compiled (gcc -O1, the same
values). :func:`mapped` compiles a Function when its work (samples × instructions) is above
:data:`COMPILE_WORK`, it is small enough to compile quickly (:data:`MAX_INSTRUCTIONS`) and a C compiler is found: CasADi's CodeGenerator writes its C, the
shared library is built once into the cache folder (``functions/<name>-<key>.so``, keyed by
the C text, the compiler, the flags and CasADi's version) and loaded with ``casadi.external``.
Below the threshold, without a compiler, or when the build fails, it is the virtual machine's
``map``: the answer is the same either way, only its cost differs.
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


def _library(fun) -> Path | None:
    """The cached shared library of ``fun`` (built if missing), or None when it cannot be built."""
    import casadi as ca

    from mascot.codegen.toolchain import compiler
    from mascot.kernel.result_cache import cache_root

    cc = compiler()
    if cc is None:
        return None
    cg = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
    cg.add(fun)
    text = cg.dump()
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
    casadi.Function
        The mapped Function: same inputs, outputs and values as ``fun.map(samples)``.
    """
    import casadi as ca

    try:
        size = int(fun.n_instructions())
    except RuntimeError:  # an MX Function: not worth compiling here
        size = 0
    if samples * size >= work and size <= MAX_INSTRUCTIONS:
        lib = _library(fun)
        if lib is not None:
            return ca.external(fun.name(), str(lib)).map(samples)
    return fun.map(samples)
