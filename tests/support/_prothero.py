"""A scalar linear test problem compiled as a mascot_sim, for the tests of the compiled adaptive methods.

Prothero-Robinson: y' = lam (y - sin t) + cos t, y(0) = 0, solution y(t) = sin t for every lam; stiff for
lam = -1e4 (h |lam| from 1e3 to 1e4 at the steps an implicit method takes), not stiff for lam = -1.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from mascot.codegen.generated_files import template_text
from mascot.codegen.toolchain import compiler
from mascot.simulate.compiled.project import SIMULATOR_TEMPLATES

# A scalar linear stiff problem (Prothero-Robinson): y' = lam (y - sin t) + cos t, y(0) = 0, lam(t) < 0 (PR_LAMBDA), with the
# solution y(t) = sin t. The simulator is compiled from the package's templates with a hand-written network
# header: one "agent" whose plant is this right-hand side, no controller state.
NETWORK = r"""
#ifndef MASCOT_NETWORK_H
#define MASCOT_NETWORK_H
#include <math.h>
#define casadi_real double
#define casadi_int long long int
#define MASCOT_NET_N 1
#define MASCOT_NET_EDGES 0
#define MASCOT_NET_NX 1
#define MASCOT_NET_M 1
#define MASCOT_NET_S 1
#define MASCOT_NET_NW 1
#define MASCOT_NET_NXN_MAX 1
#define MASCOT_NET_STEP 0.1
#define MASCOT_NET_T_FINAL 10.0
#define MASCOT_NET_EVERY 1
#define MASCOT_NET_LEADER pr_zero
#define MASCOT_NET_LEADER_DOT pr_zero
#define MASCOT_NET_SZ_ARG 7
#define MASCOT_NET_SZ_RES 2
#define MASCOT_NET_SZ_IW 1
#define MASCOT_NET_SZ_W 1
#define PR_LAMBDA (%LAMBDA%)
#define PR_DLAMBDA (%DLAMBDA%)
typedef int (*mascot_net_fn)(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
typedef const casadi_int* (*mascot_net_sparsity_fn)(casadi_int i);
typedef struct {
  mascot_net_fn ctrl, init, plant, jac, z1;
  mascot_net_sparsity_fn jac_sparsity;
  int pinned, x_off, xi_off, nxi, p_off;
} mascot_net_agent;
static int pr_zero(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  (void)arg; (void)iw; (void)w; (void)mem; res[0][0] = 0; return 0;
}
static int pr_none(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  (void)arg; (void)res; (void)iw; (void)w; (void)mem; return 0;
}
/* (t, x, u, p) -> xdot */
static int pr_plant(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  double t = arg[0][0], y = arg[1][0];
  (void)iw; (void)w; (void)mem;
  res[0][0] = PR_LAMBDA * (y - sin(t)) + cos(t);
  return 0;
}
/* (t, x, xi, xn, yd, ydot, p) -> (J, ft) */
static int pr_jac(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  double t = arg[0][0], y = arg[1][0];
  (void)iw; (void)w; (void)mem;
  res[0][0] = PR_LAMBDA;
  res[1][0] = PR_DLAMBDA * (y - sin(t)) - PR_LAMBDA * cos(t) - sin(t);
  return 0;
}
static const casadi_int pr_sp[] = {1, 1, 0, 1, 0}; /* 1 x 1 dense, compressed column */
static const casadi_int* pr_sparsity(casadi_int i) { (void)i; return pr_sp; }
static const mascot_net_agent mascot_net_agents[1] = {{pr_none, pr_none, pr_plant, pr_jac, pr_none, pr_sparsity, 0, 0, 1, 0, 0}};
static const int mascot_net_row_ptr[2] = {0, 0};
static const int mascot_net_col[1] = {0};
#endif
"""
INPUTS = """#define MASCOT_NET_NP 0
static casadi_real mascot_net_x0[1] = {0.0};
static casadi_real mascot_net_p[1] = {0};
"""


def prothero_robinson_sim(folder: Path, lam: float | str, dlam: str = "0") -> Path:
    """``folder/pr_sim``: the simulator's templates with the network header above, compiled.

    ``lam`` is a number, or a C expression in ``t`` with ``dlam`` its derivative (for f_t of the Jacobian).
    """
    for name, parts in SIMULATOR_TEMPLATES.items():  # the project's files, from the package's templates
        (folder / name).write_text(template_text("mascot.simulate.compiled", parts))
    (folder / "mascot_network.h").write_text(NETWORK.replace("%LAMBDA%", lam if isinstance(lam, str) else repr(float(lam)))
                                          .replace("%DLAMBDA%", dlam))
    (folder / "mascot_inputs.h").write_text(INPUTS)
    subprocess.run([*compiler().split(), "-O2", "-std=c99", "-ffp-contract=off", "mascot_sim.c", "-lm", "-o",
                    "pr_sim"], cwd=folder, check=True, capture_output=True)
    return folder / "pr_sim"
