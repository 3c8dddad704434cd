"""The hand-readable header ``mascot_agent.h`` and its wrappers ``mascot_agent.c``.

For every distinct controller c the header documents each input and output (own state,
neighbour outputs in neighbour order, leader signal, the internal states and their
layout, u, the internal-state derivatives), the work sizes (from the generated
``SZ_*`` macros) and the discrete update, and declares three wrappers:

- ``<ctrl>_eval(x, xn, yd, xi, u, dxi, iw, w)``: the control law and ξ̇;
- ``<ctrl>_xi0(x, xn, yd, xi0, iw, w)``: the documented initial internal state;
- ``<ctrl>_update(x, xn, yd, xi, h, u, iw, w)``: u at the start of the step and ξ
  advanced in place by one step of :mod:`.discrete_update`.

``yd`` is ignored (may be NULL) by controllers of agents that are not pinned. The
wrappers keep their argument pointer arrays on the stack, allocate nothing, write no
global and do no I/O; ``iw``, ``w`` are the caller's (``<CTRL>_SZ_IW``/``_SZ_W``
elements, one pair per thread).
"""

from __future__ import annotations

from mascot.design.values import agent_ranges

from .ctext import PRECISION_BLOCK
from .functions import WorkSize
from .project_spec import ControllerSpec, CodegenSpec
from .discrete_update import METHOD, RK4_STABILITY

__all__ = ["agent_header", "agent_source", "PAPER", "table_name"]

PAPER = "F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404"


def _rng(a: int, b: int) -> str:
    return f"[{a}]" if b - a == 1 else f"[{a}..{b - 1}]"


def _stack(parts: list[str]) -> str:
    """[a; b] for up to three parts, [a; ...; z] beyond."""
    return "[" + "; ".join(parts if len(parts) <= 3 else [parts[0], "...", parts[-1]]) + "]"


def _layout_lines(cs: ControllerSpec, m: int) -> list[str]:
    lay, lines = cs.controller.layout, []
    for q, sl in lay.eta.items():
        r = (sl.stop - sl.start) // m
        lines.append(f"xi{_rng(sl.start, sl.stop)}  eta^{q} = {_stack([f'eta^{q}{l}' for l in range(1, r + 1)])} "
                     f"({m} each), HODO of subsystem {q}, (9)-(12)")
    for q, sl in lay.W.items():
        iota = (sl.stop - sl.start) // m
        lines.append(f"xi{_rng(sl.start, sl.stop)}  W^{q} = {_stack([f'W^{q}_{l}' for l in range(1, m + 1)])} "
                     f"({iota} rules each), RBF weights of subsystem {q}, (37)/(46)/(55)/(64)")
    for q, sl in lay.alpha_bar.items():
        lines.append(f"xi{_rng(sl.start, sl.stop)}  alpha_bar^{q}, DSC filter state of (19)")
    return lines or ["(none: no observer, no network, n = 1)"]


def _macros(cs: ControllerSpec) -> str:
    return cs.name.upper()


def _block(spec: CodegenSpec, cs: ControllerSpec, sizes: dict[str, WorkSize], info: dict) -> str:
    c, m, n, M = cs.controller, spec.m, spec.n, _macros(cs)
    nm, deg, nxi = n * m, len(c.neighbours), cs.nxi
    xs = "; ".join(f"x{_rng(q * m, (q + 1) * m)} = x_i^{q + 1}" for q in range(n))
    nb = ", ".join(f"xn{_rng(k * m, (k + 1) * m)} = y_{j} (a_ij = {w:g})"
                   for k, (j, w) in enumerate(zip(c.neighbours, c.weights))) or "none"
    ws = {k: sizes[cs.name + s] for k, s in (("eval", ""), ("xi0", "_init"), ("update", "_step"))}
    iw = max(1, *(s.iw for s in ws.values()))
    w = max(1, ws["eval"].w, ws["xi0"].w, ws["update"].w + nxi)
    lines = [
        f"controller {cs.index}: agents {agent_ranges(cs.agents, dash='-')}"
        + (" (pinned: takes the leader signal yd)" if c.pinned else " (not pinned: yd is ignored, may be NULL)"),
        "",
        "inputs",
        f"  x   [{nm}]  own state x_i = {_stack([f'x_i^{q}' for q in range(1, n + 1)])}: {xs}; y_i = x_i^1",
        f"  xn  [{deg * m}]  neighbour outputs y_j = x_j^1, increasing j: {nb}",
        f"  yd  [{m if c.pinned else 0}]  leader output y^d(t)" + ("" if c.pinned else " (unused)"),
        f"  xi  [{nxi}]  internal state xi_i:",
        *(f"        {s}" for s in _layout_lines(cs, m)),
        "outputs",
        f"  u   [{spec.s}]  control input u_i, (63) (first order: the law of (36) for n = 1)",
        f"  dxi [{nxi}]  d xi_i / dt, same layout as xi",
        "",
        "initial internal state (xi0): eta(0) = -k x^q(0) so that D_hat(0) = 0, W(0) = 0, alpha_bar(0) = alpha(0)",
        f"discrete update (update): {METHOD}; local error O(h^5), global O(h^4) for the held inputs,",
        "  plus the O(h) sample-and-hold difference from the continuous-time controller;",
        (f"  fastest internal mode |lambda| = {info['rate']:.6g} 1/s at the initial state: RK4 is stable for"
         f" h < {RK4_STABILITY} / |lambda| = {info['h_max']:.6g} s;" if info["h_max"] else "  no internal modes;"),
        f"  one-step error at h = {info['h']:g} s: {info['accuracy']:.3g} (relative, vs 64 substeps of h/64)",
        f"work: iw[{M}_SZ_IW] = {iw}, w[{M}_SZ_W] = {w} (from the generated SZ_* macros)",
    ]
    body = "\n".join((" * " + s).rstrip() for s in lines)
    pinned_yd = "yd, " if c.pinned else ""
    sz = {k: f"{cs.name}{s}" for k, s in (("eval", ""), ("xi0", "_init"), ("update", "_step"))}
    return f"""/* ------------------------------------------------------------------------------------------
{body}
 */
#define {M}_NX {nm}
#define {M}_NXN {deg * m}
#define {M}_NYD {m if c.pinned else 0}
#define {M}_NXI {nxi}
#define {M}_NU {spec.s}
#define {M}_PINNED {1 if c.pinned else 0}
#define {M}_SZ_IW MASCOT_MAX(1, MASCOT_MAX({sz['eval']}_SZ_IW, MASCOT_MAX({sz['xi0']}_SZ_IW, {sz['update']}_SZ_IW)))
#define {M}_SZ_W MASCOT_MAX(1, MASCOT_MAX({sz['eval']}_SZ_W, MASCOT_MAX({sz['xi0']}_SZ_W, {sz['update']}_SZ_W + {nxi})))
/* u, dxi = law(x, xn, {pinned_yd}xi) */
int {cs.name}_eval(const casadi_real* x, const casadi_real* xn, const casadi_real* yd, const casadi_real* xi,
    casadi_real* u, casadi_real* dxi, casadi_int* iw, casadi_real* w);
/* xi0 = initial internal state(x, xn, {pinned_yd.rstrip(', ') or 'no yd'}) */
int {cs.name}_xi0(const casadi_real* x, const casadi_real* xn, const casadi_real* yd, casadi_real* xi0,
    casadi_int* iw, casadi_real* w);
/* u = law at the start of the step; xi <- one RK4 step of size h (in place) */
int {cs.name}_update(const casadi_real* x, const casadi_real* xn, const casadi_real* yd, casadi_real* xi,
    casadi_real h, casadi_real* u, casadi_int* iw, casadi_real* w);
"""


def agent_header(spec: CodegenSpec, sizes: dict[str, WorkSize], info: dict[int, dict], real: str,
                 versions: str) -> str:
    """The text of ``mascot_agent.h`` (``info[c]``: rate, h_max, h, accuracy of controller c)."""
    from . import naming

    agents = "\n".join(f" *   agent {i + 1} -> controller {c}" for i, c in enumerate(spec.agent_ctrl))
    includes = "\n".join(f'#include "{naming.ctrl_file(cs.index)}.h"' for cs in spec.controllers)
    blocks = "\n".join(_block(spec, cs, sizes, info[cs.index]) for cs in spec.controllers)
    return f"""/* mascot_agent.h: the distributed adaptive NN + HODO consensus controllers of design
 * {naming.c_identifier(spec.design)} (N = {spec.N} agents, order n = {spec.n}, m = {spec.m}, s = {spec.s} inputs),
 * laws (16)-(19), (36)-(64) and the HODO (9)-(12) of {PAPER}.
 * Generated by {versions}. Do not edit: regenerate with `mascot codegen`.
 *
 * Numbers: casadi_real is {real} (mascot codegen --float: float), casadi_int is long long int
 * (both #ifndef defaults of the generated sources: -Dcasadi_int=int gives an embedded build).
 * Calls: 0 on success; check outputs with isfinite (never build with -ffast-math).
 * Thread safety: a call reads its arguments and writes its outputs and the caller's iw, w only;
 * no allocation, no global written, no I/O. Use one (iw, w) pair per thread.
 *
{agents}
 */
#ifndef MASCOT_AGENT_H
#define MASCOT_AGENT_H
{includes}
#ifdef __cplusplus
extern "C" {{
#endif
#define MASCOT_MAX(a, b) ((a) > (b) ? (a) : (b))
{PRECISION_BLOCK if real == "float" else ""}{blocks}
{_table_decl(spec)}
#ifdef __cplusplus
}} /* extern "C" */
#endif
#endif /* MASCOT_AGENT_H */
"""


def _wrappers(cs: ControllerSpec) -> str:
    f, M, yd = cs.name, _macros(cs), "arg[k++] = yd; " if cs.controller.pinned else "(void)yd; "
    return f"""
int {f}_eval(const casadi_real* x, const casadi_real* xn, const casadi_real* yd, const casadi_real* xi,
    casadi_real* u, casadi_real* dxi, casadi_int* iw, casadi_real* w) {{
  const casadi_real* arg[{f}_SZ_ARG];
  casadi_real* res[{f}_SZ_RES];
  int k = 0;
  arg[k++] = x; arg[k++] = xn; {yd}arg[k++] = xi;
  res[0] = u; res[1] = dxi;
  return {f}(arg, res, iw, w, 0);
}}

int {f}_xi0(const casadi_real* x, const casadi_real* xn, const casadi_real* yd, casadi_real* xi0,
    casadi_int* iw, casadi_real* w) {{
  const casadi_real* arg[{f}_init_SZ_ARG];
  casadi_real* res[{f}_init_SZ_RES];
  int k = 0;
  arg[k++] = x; arg[k++] = xn; {yd}
  res[0] = xi0;
  return {f}_init(arg, res, iw, w, 0);
}}

int {f}_update(const casadi_real* x, const casadi_real* xn, const casadi_real* yd, casadi_real* xi,
    casadi_real h, casadi_real* u, casadi_int* iw, casadi_real* w) {{
  const casadi_real* arg[{f}_step_SZ_ARG];
  casadi_real* res[{f}_step_SZ_RES];
  casadi_real* next = w + {f}_step_SZ_W; /* xi+ after the step's own work */
  int k = 0, j, flag;
  arg[k++] = x; arg[k++] = xn; {yd}arg[k++] = xi; arg[k++] = &h;
  res[0] = u; res[1] = next;
  flag = {f}_step(arg, res, iw, w, 0);
  for (j = 0; j < {M}_NXI; ++j) xi[j] = next[j];
  return flag;
}}
"""


def table_name(spec: CodegenSpec) -> str:
    """The C name of the agents table, ``<prefix>_agents``."""
    return f"{spec.prefix}_agents"


def _table_decl(spec: CodegenSpec) -> str:
    p, P = spec.prefix, spec.prefix.upper()
    return f"""/* ------------------------------------------------------------------------------------------
 * The agents table: {table_name(spec)}[i - 1] is agent i's controller (its three functions), its
 * neighbours j (1-based, increasing: the order of xn) with their a_ij, and its pinning gain h_i
 * (pinned = h_i > 0: pass yd). Agents that share a controller share its functions, not their
 * neighbour lists. Defined in mascot_agent.c.
 */
#define {P}_N_AGENTS {spec.N}
typedef int (*{p}_eval_fn)(const casadi_real* x, const casadi_real* xn, const casadi_real* yd,
    const casadi_real* xi, casadi_real* u, casadi_real* dxi, casadi_int* iw, casadi_real* w);
typedef int (*{p}_xi0_fn)(const casadi_real* x, const casadi_real* xn, const casadi_real* yd,
    casadi_real* xi0, casadi_int* iw, casadi_real* w);
typedef int (*{p}_update_fn)(const casadi_real* x, const casadi_real* xn, const casadi_real* yd,
    casadi_real* xi, casadi_real h, casadi_real* u, casadi_int* iw, casadi_real* w);
typedef struct {{
  int agent;                  /* i, 1-based */
  int controller;             /* c of mascot_ctrl<c>, 1-based */
  {p}_eval_fn eval;
  {p}_xi0_fn xi0;
  {p}_update_fn update;
  int pinned;                 /* 1 if h_i > 0 (the functions read yd) */
  casadi_real pinning;        /* h_i */
  int n_neighbours;           /* deg_i; xn holds deg_i * m values */
  const int* neighbours;      /* j, 1-based, increasing (NULL if none) */
  const casadi_real* weights; /* a_ij, same order (NULL if none) */
  int nxi;                    /* internal states */
  int sz_iw, sz_w;            /* work sizes of this controller */
}} {p}_agent_t;
extern const {p}_agent_t {table_name(spec)}[{P}_N_AGENTS];
"""


def _table_def(spec: CodegenSpec, adjacency, pinning, real: str) -> str:
    def lit(v: float) -> str:
        return f"MASCOT_F({float(v)!r})" if real == "float" else repr(float(v))

    lists, rows = [], []
    for i in range(spec.N):
        cs = spec.controllers[spec.agent_ctrl[i] - 1]
        nb = [j + 1 for j in spec.col[spec.row_ptr[i]:spec.row_ptr[i + 1]]]
        nbs, ws = "NULL", "NULL"
        if nb:
            lists.append(f"static const int {spec.prefix}_nb{i + 1}[{len(nb)}] = {{{', '.join(map(str, nb))}}};")
            lists.append(f"static const casadi_real {spec.prefix}_a{i + 1}[{len(nb)}] = "
                         f"{{{', '.join(lit(adjacency[i][j - 1]) for j in nb)}}};")
            nbs, ws = f"{spec.prefix}_nb{i + 1}", f"{spec.prefix}_a{i + 1}"
        M, f = _macros(cs), cs.name
        rows.append(f"  {{{i + 1}, {cs.index}, {f}_eval, {f}_xi0, {f}_update, {M}_PINNED, {lit(pinning[i])}, "
                    f"{len(nb)}, {nbs}, {ws}, {M}_NXI, {M}_SZ_IW, {M}_SZ_W}}")
    body = ",\n".join(rows)
    return "\n".join(lists) + f"""
const {spec.prefix}_agent_t {table_name(spec)}[{spec.prefix.upper()}_N_AGENTS] = {{
{body}
}};
"""


def agent_source(spec: CodegenSpec, versions: str, adjacency=None, pinning=None, real: str = "double") -> str:
    """The text of ``mascot_agent.c``: the wrappers declared in ``mascot_agent.h`` and the agents table.

    ``adjacency`` (N x N) and ``pinning`` (N) are the design's a_ij and h_i; without them
    the weights are the controllers' own and h_i is 1 for pinned agents, 0 otherwise.
    """
    import numpy as np

    if adjacency is None or pinning is None:
        adjacency, pinning = np.zeros((spec.N, spec.N)), np.zeros(spec.N)
        for i in range(spec.N):
            c = spec.controllers[spec.agent_ctrl[i] - 1].controller
            pinning[i] = 1.0 if c.pinned else 0.0
            for j, a in zip(spec.col[spec.row_ptr[i]:spec.row_ptr[i + 1]], c.weights):
                adjacency[i][j] = a
    body = "".join(_wrappers(cs) for cs in spec.controllers)
    return f"""/* mascot_agent.c: wrappers of the generated controllers and the agents table (see mascot_agent.h).
 * Generated by {versions}. Do not edit. */
#include <stddef.h>

#include "mascot_agent.h"
{body}
{_table_def(spec, np.asarray(adjacency, dtype=float), np.asarray(pinning, dtype=float).ravel(), real)}"""
