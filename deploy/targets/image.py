"""The test image of a target: the ``target/`` folder, a fixed input sequence, the C that replays it, the
CasADi reference.

:func:`write_target` adds the folder ``target/`` to a generated project: the
freestanding test image (``templates/startup.c`` with the vector table, ``templates/mps2.ld``,
newlib with semihosting for output), its test program and data (below) and a
``Makefile`` (``templates/Makefile.in``) that also builds the same test program for the
host (``test_host``).

For every distinct controller c the sequence is ``steps`` measurements (x, xn, yd) drawn
once on the host (:func:`mascot.codegen.operating_points.random_inputs`, seed 17: centre +/- max(1, |centre|)
around its first agent's t = 0 point), rounded to the build's ``casadi_real`` and written
into ``test_data.h`` as exact literals. ``test_main.c`` computes ξ(0) with ``_xi0`` from
the first measurement, then calls ``_update`` (the discrete update of docs/codegen.md,
h = the design's step) once per measurement, and prints ξ(0), then u and ξ⁺ after every
step as the hexadecimal bit patterns of the values (no floating-point formatting, so the
target prints exactly what it computed). The same file is compiled for the host
(``test_host``, the reference of the same precision) and, with ``-DMASCOT_TARGET``,
for the target, where it also measures the stack high-water mark of one ``_update``
(the stack below the caller painted with a pattern) and the SysTick ticks of all
updates (instructions under ``qemu -icount shift=0``, :mod:`.qemu_run`).

:func:`casadi_reference` replays the same sequence through the double CasADi step
Function: the figure "max error vs CasADi".
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from mascot.codegen import naming
from mascot.codegen.discrete_update import update_expressions
from mascot.codegen.example import literal
from mascot.codegen.generated_files import template_text
from mascot.codegen.operating_points import random_inputs
from mascot.codegen.project_spec import CodegenSpec
from mascot.kernel.errors import UsageError
from .boards import TARGET_DIR, Target

__all__ = ["STEPS", "SEED", "input_sequence", "test_data_header", "test_main_source", "casadi_reference",
           "write_target"]

_PACKAGE = "mascot.deploy.targets"

STEPS = 100
SEED = 17


def input_sequence(spec: CodegenSpec, real: str, steps: int = STEPS) -> dict[int, list[np.ndarray]]:
    """Per controller index, [x, xn, (yd)] each of shape (steps, size), rounded to ``real``."""
    dtype = np.float32 if real == "float" else np.float64
    out = {}
    for cs in spec.controllers:
        ins = random_inputs(spec, cs, steps, SEED)[:-1]  # measurements only; xi evolves
        out[cs.index] = [np.asarray(a.T, dtype=dtype).astype(np.float64) for a in ins]
    return out


def _table(name: str, a: np.ndarray, real: str) -> str:
    rows = [", ".join(literal(v, real) for v in row) or literal(0.0, real) for row in a]
    width = max(1, a.shape[1])
    return (f"static const casadi_real {name}[{a.shape[0]}][{width}] = {{\n"
            + ",\n".join(f"  {{{r}}}" for r in rows) + "\n};\n")


def test_data_header(spec: CodegenSpec, real: str, step: float, steps: int = STEPS) -> str:
    """The text of ``test_data.h``: the sequence of :func:`input_sequence` and h."""
    seq = input_sequence(spec, real, steps)
    parts = [f"/* test_data.h: the fixed input sequence of the target test (mascot codegen --target), "
             f"{steps} steps per controller. */",
             "#ifndef MASCOT_TEST_DATA_H", "#define MASCOT_TEST_DATA_H", f"#define TD_STEPS {steps}",
             f"static const casadi_real td_h = {literal(step, real)};"]
    for cs in spec.controllers:
        x, xn, *yd = seq[cs.index]
        parts.append(_table(f"td{cs.index}_x", x, real))
        parts.append(_table(f"td{cs.index}_xn", xn if xn.shape[1] else np.zeros((steps, 1)), real))
        parts.append(_table(f"td{cs.index}_yd", yd[0] if yd else np.zeros((steps, 1)), real))
    parts.append("#endif")
    return "\n".join(parts) + "\n"


_PRELUDE = r"""/* test_main.c: replays test_data.h through every distinct controller's _update and prints the
 * results as bit patterns (see mascot.deploy.targets.image). Host and target build of the same file. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "mascot_agent.h"
#include "test_data.h"

#ifdef MASCOT_TARGET
extern void initialise_monitor_handles(void);
extern uint32_t __stack_bottom;
#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)
#define PAINT 0xA5A5A5A5u
static uint32_t* stack_pointer(void) {
  uint32_t* sp;
  __asm volatile("mov %0, sp" : "=r"(sp));
  return sp;
}
static void paint(void) {
  uint32_t* p = &__stack_bottom;
  uint32_t* top = stack_pointer() - 16;
  while (p < top) *p++ = PAINT;
}
static unsigned long used_stack(void) {
  uint32_t* p = &__stack_bottom;
  uint32_t* top = stack_pointer();
  while (p < top && *p == PAINT) ++p;
  return (unsigned long)((uintptr_t)top - (uintptr_t)p);
}
static void calibrate(void) { /* 100000 iterations of a 2-instruction loop: 200000 instructions */
  uint32_t n = 100000u, t0, t1;
  SYST_RVR = 0xFFFFFFu; SYST_CVR = 0u; SYST_CSR = 5u;
  t0 = SYST_CVR;
  __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
  t1 = SYST_CVR;
  printf("calibration %lu\n", (unsigned long)((t0 - t1) & 0xFFFFFFu));
}
#endif

static void put(const char* tag, int c, int k, const casadi_real* v, int n) {
  static const char hex[] = "0123456789abcdef";
  char buf[40 + 2 * sizeof(casadi_real) * 64];
  int j, b, at = 0;
  at = sprintf(buf, "%s %d %d", tag, c, k);
  for (j = 0; j < n; ++j) {
    unsigned char bytes[sizeof(casadi_real)];
    memcpy(bytes, &v[j], sizeof(casadi_real));
    buf[at++] = ' ';
    for (b = (int)sizeof(casadi_real) - 1; b >= 0; --b) {
      buf[at++] = hex[bytes[b] >> 4];
      buf[at++] = hex[bytes[b] & 15];
    }
    if (at > (int)sizeof(buf) - 2 * (int)sizeof(casadi_real) - 4) { buf[at] = 0; fputs(buf, stdout); at = 0; }
  }
  buf[at++] = '\n';
  buf[at] = 0;
  fputs(buf, stdout);
}
"""


def test_main_source(spec: CodegenSpec) -> str:
    """The text of ``test_main.c`` (see the module docstring)."""
    blocks = []
    for cs in spec.controllers:
        c, f, M = cs.index, cs.name, cs.name.upper()
        blocks.append(f"""  {{ /* controller {c} */
    static casadi_real xi[{M}_NXI > 0 ? {M}_NXI : 1], u[{M}_NU > 0 ? {M}_NU : 1];
    static casadi_int iw[{M}_SZ_IW];
    static casadi_real w[{M}_SZ_W];
    int k;
    if ({f}_xi0(td{c}_x[0], td{c}_xn[0], td{c}_yd[0], xi, iw, w)) return 2;
    put("xi0", {c}, 0, xi, {M}_NXI);
#ifdef MASCOT_TARGET
    {{
      casadi_real xs[{M}_NXI > 0 ? {M}_NXI : 1], us[{M}_NU > 0 ? {M}_NU : 1];
      uint32_t t0, t1;
      memcpy(xs, xi, sizeof xi);
      paint();
      if ({f}_update(td{c}_x[0], td{c}_xn[0], td{c}_yd[0], xs, td_h, us, iw, w)) return 2;
      printf("stack {c} %lu\\n", used_stack());
      memcpy(xs, xi, sizeof xi);
      SYST_RVR = 0xFFFFFFu; SYST_CVR = 0u; SYST_CSR = 5u;
      t0 = SYST_CVR;
      for (k = 0; k < TD_STEPS; ++k)
        if ({f}_update(td{c}_x[k], td{c}_xn[k], td{c}_yd[k], xs, td_h, us, iw, w)) return 2;
      t1 = SYST_CVR;
      printf("ticks {c} %lu %d\\n", (unsigned long)((t0 - t1) & 0xFFFFFFu), TD_STEPS);
    }}
#endif
    for (k = 0; k < TD_STEPS; ++k) {{
      if ({f}_update(td{c}_x[k], td{c}_xn[k], td{c}_yd[k], xi, td_h, u, iw, w)) return 2;
      put("u", {c}, k, u, {M}_NU);
      put("xi", {c}, k, xi, {M}_NXI);
    }}
  }}""")
    body = "\n".join(blocks)
    return _PRELUDE + f"""
int main(void) {{
#ifdef MASCOT_TARGET
  initialise_monitor_handles();
  calibrate();
#endif
  printf("sizeof casadi_real %d\\n", (int)sizeof(casadi_real));
{body}
  printf("done\\n");
  return 0;
}}
"""


def casadi_reference(spec: CodegenSpec, real: str, step: float, steps: int = STEPS) -> dict[int, dict]:
    """The sequence through the double CasADi Functions: per controller ``{"xi0", "u", "xi"}``.

    ``u`` has shape (steps, s), ``xi`` (steps, nxi): after each update, as printed.
    """
    seq = input_sequence(spec, real, steps)
    if real == "float":
        step = float(np.float32(step))  # the h the target uses
    out = {}
    for cs in spec.controllers:
        meas = seq[cs.index]
        stepf = ca.Function("mascot_target_step", *update_expressions(cs.controller.function)[:2])
        xi = np.asarray(cs.controller.init(*[m[0] for m in meas]), dtype=float).ravel()
        xi0, us, xis = xi.copy(), [], []
        for k in range(steps):
            u, xi = stepf(*[m[k] for m in meas], xi, step)
            xi = np.asarray(xi, dtype=float).ravel()
            us.append(np.asarray(u, dtype=float).ravel())
            xis.append(xi)
        out[cs.index] = {"xi0": xi0, "u": np.array(us), "xi": np.array(xis)}
    return out


def write_target(gen, target: Target, steps: int = STEPS) -> list[str]:
    """Write ``target/`` into the generated project ``gen`` (:class:`mascot.simulate.compiled.project.Generated`); return its files.

    The files are relative to the project folder (``target/Makefile``, ...).
    """
    from mascot.kernel.files import write_file

    folder = Path(gen.out_dir) / TARGET_DIR
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise UsageError(f"{folder} exists and is not a folder", option="-o")
    folder.mkdir(exist_ok=True)
    spec = gen.spec
    ctrl_src = " ".join(f"{naming.ctrl_file(cs.index)}.c" for cs in spec.controllers)
    subs = {"GENERATOR": naming.GENERATOR_VERSION, "TARGET": target.name, "MACHINE": target.machine,
            "CPU_FLAGS": target.cpu_flags, "CTRL_SRC": ctrl_src}
    texts = {
        "Makefile": template_text(_PACKAGE, "Makefile.in", subs),
        "mps2.ld": template_text(_PACKAGE, "mps2.ld", subs),
        "startup.c": template_text(_PACKAGE, "startup.c", subs),
        "test_main.c": test_main_source(spec),
        "test_data.h": test_data_header(spec, gen.real, gen.manifest["step"], steps),
    }
    for name, text in texts.items():
        write_file(folder / name, text, option="-o", replace=gen.force)
    return [f"{TARGET_DIR}/{name}" for name in texts]
