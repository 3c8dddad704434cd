"""What each FMU exposes: its variables (with the paper's symbols), value references and C configuration.

Two kinds of FMI 2.0 co-simulation FMU are made from one generated project
(:class:`~mascot.simulate.compiled.project.Generated`):

``<name>_closed_loop.fmu`` (:func:`closed_loop_fmu`)
    The whole closed loop of ``mascot_sim.c``: no inputs; outputs ``y[i,l]`` (y_i = x_i^1),
    ``u[i,l]`` (u_i of (63)), ``z1[i,l]`` (z_i^1 of (16)), ``yd[l]`` (y^d(t)); the
    agents' states ``x[i,q,l]`` (x_i^q) as locals; fixed parameters ``method`` (rk4 or
    rk45), ``step`` (h), ``rtol``, ``atol``, ``state_limit``, the initial states
    ``x0[i,q,l]`` and the plants' runtime parameters ``agent[i].NAME``.
``<name>_controller_<i>.fmu`` (:func:`controller_fmu`)
    Agent i's controller: inputs ``x[q,l]`` (x_i^q), ``y_j[l]`` for every neighbour j
    (y_j = x_j^1, increasing j) and ``yd[l]`` when pinned; output ``u[l]``; the internal
    state ξ_i as locals named by its layout (``eta_q[r,l]``, ``W_q[l,k]``, ``alpha_bar_q[l]``).

Real value references are numbered in ``ModelVariables`` order, one block per array;
``fmu_config.h`` holds each block's first reference as a macro (``FMU_VR_Y``, ...), so the
XML (:mod:`.model_description`) and the C (``templates/fmu_*.c``) read one list. Gains are not
variables: every gain is a literal of the generated C (the build is not tunable), so
none can be changed through the FMU. Units are declared for the built-in
``quadrotor_attitude`` model of Section IV (x^1 in rad, x^2 in rad/s, u in N: G^2 =
diag(l/I) with l in m and I in kg m^2); other models are dimensionless as far as mascot
knows and carry no unit.
"""

from __future__ import annotations

import re
import uuid
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from mascot.design.values import agent_ranges
from mascot.codegen import naming
from .model_description import Enumeration, Unit, Variable
from mascot.codegen.agent_library import PAPER
from mascot.codegen.c_literals import c_double, c_table

if TYPE_CHECKING:
    from mascot.design.resolved import Design
    from mascot.simulate.compiled.project import Generated

__all__ = ["FmuSpec", "closed_loop_fmu", "controller_fmu", "FMU_VERSION", "MODEL_UNITS", "METHOD_TYPE",
           "unit_wrapper"]

#: Bumped whenever the FMU sources or model descriptions change for the same generated project (part of the GUID).
FMU_VERSION = "mascot-fmu-2"

#: Units per built-in model: (unit of x^q for q = 1..n, unit of u). Section IV: angles, rates, thrust.
MODEL_UNITS: dict[str, tuple[tuple[str, ...], str]] = {"quadrotor_attitude": (("rad", "rad/s"), "N")}

_UNITS = {"rad": Unit("rad", (("rad", 1),)), "rad/s": Unit("rad/s", (("s", -1), ("rad", 1))),
          "N": Unit("N", (("kg", 1), ("m", 1), ("s", -2))), "s": Unit("s", (("s", 1),))}

#: The closed loop's integration methods (the Enumeration type of ``method``).
METHOD_TYPE = Enumeration("Method", (
    ("rk4", 1, "classical RK4 at the fixed step h (`step`), as mascot simulate --backend c (the default)"),
    ("rk45", 2, "the compiled adaptive Dormand-Prince 5(4), tolerances rtol and atol, as --backend c --method rk45"),
))

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class FmuSpec:
    """One FMU to write.

    Attributes
    ----------
    kind : str
        ``"closed_loop"`` or ``"controller"``.
    agent : int or None
        The agent (1-based) of a controller FMU.
    identifier : str
        ``modelIdentifier``: a C identifier, the name of ``binaries/linux64/<identifier>.so``.
    file_name : str
        The archive's name, ``<name>_closed_loop.fmu`` or ``<name>_controller_<i>.fmu``.
    guid, model_name, description : str
    variables : tuple of Variable
    units : tuple of Unit
    enumerations : tuple of Enumeration
    experiment : dict
        ``DefaultExperiment``.
    template : str
        The FMU's C source in ``templates/`` (``fmu_closed_loop.c`` or ``fmu_controller.c``).
    project_files : tuple of str
        Files of the generated project copied into ``sources/``.
    wrapped : tuple of str
        Stems of the project's C files compiled through a wrapper ``fmu_unit_<stem>.c``
        (:func:`unit_wrapper`: double, symbols hidden).
    config : str
        The text of ``fmu_config.h``.
    """

    kind: str
    agent: int | None
    identifier: str
    file_name: str
    guid: str
    model_name: str
    description: str
    variables: tuple[Variable, ...]
    units: tuple[Unit, ...]
    enumerations: tuple[Enumeration, ...]
    experiment: dict
    template: str
    project_files: tuple[str, ...]
    wrapped: tuple[str, ...]
    config: str

    @property
    def source_files(self) -> list[str]:
        """The compilation units of ``sources/`` (``CoSimulation/SourceFiles``)."""
        return [self.template, *(f"fmu_unit_{s}.c" for s in self.wrapped)]


def _guid(gen: Generated, kind: str, agent: int | None) -> str:
    """A name-based UUID (RFC 4122 version 5) of the generated code's hash and the FMU's identity, in braces."""
    name = f"{FMU_VERSION}:{gen.manifest['hash']}:{kind}:{agent or 0}"
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "urn:mascot:" + name)) + "}"


def unit_wrapper(stem: str) -> str:
    """The text of ``fmu_unit_<stem>.c``: ``<stem>.c`` compiled in double, its symbols hidden in the library."""
    return f"""/* fmu_unit_{stem}.c: compiles {stem}.c (CasADi) for the FMU.
 * Generated by mascot ({naming.GENERATOR_VERSION}). In double whatever the project's --float (the FMU's fmi2Real is double); its functions are not exported
 * from the shared library (only the fmi2 functions are), so several FMUs load into one process. */
#define casadi_real double
#define MASCOT_REAL_DOUBLE
#if defined(__GNUC__) && !defined(_WIN32)
#define CASADI_SYMBOL_EXPORT __attribute__((visibility("hidden")))
#else
#define CASADI_SYMBOL_EXPORT
#endif
#include "{stem}.c"
"""


class _Vars:
    """Accumulates variables, numbering Real value references in order and recording each block's first."""

    def __init__(self) -> None:
        self.items: list[Variable] = []
        self.blocks: dict[str, int] = {}
        self.next_real = 0

    def block(self, key: str) -> None:
        self.blocks[key] = self.next_real

    def real(self, name: str, causality: str, variability: str, description: str, **kw) -> None:
        self.items.append(Variable(name, self.next_real, causality, variability, description, **kw))
        self.next_real += 1

    def macros(self) -> str:
        rows = [f"#define FMU_VR_{k} {v}" for k, v in self.blocks.items()]
        return "\n".join([*rows, f"#define FMU_NVR_REAL {self.next_real}"])


def _units(design: Design) -> tuple[tuple[str, ...], str] | None:
    return MODEL_UNITS.get(design.system.model)


def _experiment(design: Design, step: float) -> dict:
    return {"startTime": 0.0, "stopTime": float(design.simulation.t_final), "stepSize": float(step)}


def _header(title: str, identifier: str, guid: str, body: str) -> str:
    return f"""/* fmu_config.h: {title}. Generated by mascot ({naming.GENERATOR_VERSION}, {FMU_VERSION}).
 * Do not edit: the value references match modelDescription.xml (one list, mascot.deploy.fmu.interface). */
#ifndef MASCOT_FMU_CONFIG_H
#define MASCOT_FMU_CONFIG_H
#define FMU_IDENTIFIER "{identifier}"
#define FMU_GUID "{guid}"
{body}
#endif /* MASCOT_FMU_CONFIG_H */
"""


def closed_loop_fmu(gen: Generated, design: Design) -> FmuSpec:
    """The closed-loop FMU of the generated project ``gen`` (of ``design``), see the module docstring.

    Parameters
    ----------
    gen : Generated
        From :func:`mascot.simulate.compiled.project.generate_project` (its ``spec`` and ``manifest["hash"]`` are used).
    design : Design
        The design ``gen`` was generated from (initial states, weights, pinning, units).

    Returns
    -------
    FmuSpec
    """
    from mascot.simulate.output_grid import output_step_for
    from mascot.simulate.simulation import TOLERANCES
    from mascot.simulate.compiled.runtime_inputs import runtime_inputs

    spec = gen.spec
    N, n, m, s = spec.N, spec.n, spec.m, spec.s
    units = _units(design)
    ux = units[0] if units else (None,) * n
    uu = units[1] if units else None
    inp = runtime_inputs(design)
    A = np.asarray(design.graph.adjacency, dtype=float)
    pin = np.asarray(design.graph.pinning, dtype=float)
    v = _Vars()
    v.block("Y")
    for i in range(1, N + 1):
        for l in range(1, m + 1):
            v.real(f"y[{i},{l}]", "output", "continuous", f"y_{i} = x_{i}^1, component {l}: output of agent {i}, "
                   "plant (1)", initial="calculated", unit=ux[0], depends=())
    v.block("U")
    for i in range(1, N + 1):
        for l in range(1, s + 1):
            v.real(f"u[{i},{l}]", "output", "continuous", f"u_{i}, component {l}: control input of agent {i}, "
                   "law (63), from its generated controller at the FMU's time", initial="calculated", unit=uu,
                   depends=())
    v.block("Z1")
    for i in range(1, N + 1):
        nb = [j + 1 for j in spec.col[spec.row_ptr[i - 1]:spec.row_ptr[i]]]
        terms = " + ".join(f"{A[i - 1, j - 1]:g} (y_{i} - y_{j})" for j in nb) or "0"
        lead = f" + {pin[i - 1]:g} (y_{i} - y^d)" if pin[i - 1] > 0 else ""
        for l in range(1, m + 1):
            v.real(f"z1[{i},{l}]", "output", "continuous", f"z_{i}^1 = {terms}{lead}, component {l}: consensus "
                   "tracking error (16)", initial="calculated", unit=ux[0], depends=())
    v.block("YD")
    for l in range(1, m + 1):
        v.real(f"yd[{l}]", "output", "continuous", f"y^d(t), component {l}: the leader's output", initial="calculated",
               unit=ux[0], depends=())
    v.block("X")
    for i in range(1, N + 1):
        for q in range(1, n + 1):
            for l in range(1, m + 1):
                v.real(f"x[{i},{q},{l}]", "local", "continuous", f"x_{i}^{q}, component {l}: state of agent {i}, "
                       f"subsystem {q} of plant (1)", initial="calculated", unit=ux[q - 1])
    v.block("STEP")
    v.real("step", "parameter", "fixed", "h: the fixed RK4 step (method rk4); a communication step H is taken as "
           "H / h steps of h (equal shorter steps if H is not a multiple)", initial="exact",
           start=design.simulation.step, unit="s")
    v.block("RTOL")
    v.real("rtol", "parameter", "fixed", "relative tolerance of method rk45", initial="exact", start=TOLERANCES["rtol"])
    v.block("ATOL")
    v.real("atol", "parameter", "fixed", "absolute tolerance of method rk45", initial="exact", start=TOLERANCES["atol"])
    v.block("STATE_LIMIT")
    v.real("state_limit", "parameter", "fixed", "fmi2DoStep returns fmi2Error (diverged) once a state is not "
           "finite or |w| exceeds this (mascot_sim's STATE_LIMIT)", initial="exact", start=1e6)
    v.block("X0")
    for i in range(1, N + 1):
        for q in range(1, n + 1):
            for l in range(1, m + 1):
                k = (i - 1) * n * m + (q - 1) * m + (l - 1)
                v.real(f"x0[{i},{q},{l}]", "parameter", "fixed", f"x_{i}^{q}(0), component {l}: initial state of "
                       f"agent {i} (agents[{i}].initial_state)", initial="exact", start=float(inp.x0[k]),
                       unit=ux[q - 1])
    v.block("P")
    for k, (label, value) in enumerate(zip(inp.labels, inp.p)):
        i, pname = _agent_parameter(label)
        name = f"agent[{i}].{pname}" if _IDENT.fullmatch(pname) else f"p[{k + 1}]"
        v.real(name, "parameter", "fixed", f"{label}: a runtime parameter of agent {i}'s plant (used only by its "
               "uncertainty or disturbance)", initial="exact", start=float(value))
    variables = list(v.items)
    variables.insert(variables.index(next(x for x in variables if x.name == "rtol")),
                     Variable("method", 0, "parameter", "fixed", "integration method of the closed loop",
                              kind="Enumeration", initial="exact", start=1, declared_type=METHOD_TYPE.name))
    body = f"""{v.macros()}
#define FMU_VR_METHOD 0
#define FMU_METHOD_RK4 1
#define FMU_METHOD_RK45 2
#define FMU_RTOL_START {c_double(TOLERANCES['rtol'])}
#define FMU_ATOL_START {c_double(TOLERANCES['atol'])}
#define FMU_STATE_LIMIT_START 1e6"""
    identifier = f"{spec.prefix}_closed_loop"
    guid = _guid(gen, "closed_loop", None)
    used = {x.unit for x in variables if x.unit}
    stems = [naming.ctrl_file(cs.index) for cs in spec.controllers]
    files = [f"{st}.{e}" for st in stems for e in ("c", "h")]
    files += [f"{naming.MODEL_FILE}.c", f"{naming.MODEL_FILE}.h", naming.NETWORK_HEADER, naming.INPUTS_HEADER,
              naming.SIM_SOURCE, "mascot_dopri.h"]
    return FmuSpec(
        "closed_loop", None, identifier, f"{naming.c_identifier(design.name)}_closed_loop.fmu", guid,
        f"{design.name}: closed loop", f"The closed loop of design {design.name}: leader, {N} agents' plants (1) and "
        f"their distributed adaptive NN + HODO consensus controllers, laws (16)-(19), (36)-(64), HODO (9)-(12) of "
        f"{PAPER}; mascot's compiled simulator (RK4 or Dormand-Prince) inside the FMU.",
        tuple(variables), tuple(_UNITS[u] for u in sorted(used)), (METHOD_TYPE,),
        _experiment(design, output_step_for(design.simulation.t_final, design.simulation.step)), "fmu_closed_loop.c",
        tuple(files), (*stems, naming.MODEL_FILE), _header(f"the closed loop of {naming.c_identifier(design.name)}",
                                                            identifier, guid, body))


def _agent_parameter(label: str) -> tuple[int, str]:
    """``agents[i].parameters.NAME`` -> (i, NAME)."""
    head, _, name = label.partition(".parameters.")
    return int(head[len("agents["):-1]), name


def _layout_names(lay, n: int, m: int) -> list[tuple[str, str]]:
    """(name, description) of every component of ξ, in layout order (see the module docstring)."""
    out: list[tuple[int, str, str]] = []
    for q, sl in lay.eta.items():
        r = (sl.stop - sl.start) // m
        for ell in range(1, r + 1):
            for l in range(1, m + 1):
                out.append((sl.start + (ell - 1) * m + l - 1, f"eta_{q}[{ell},{l}]",
                            f"η_i^{{{q}{ell}}}, component {l}: state {ell} of the higher-order disturbance observer "
                            f"(HODO) of subsystem {q}, (9)-(12)"))
    for q, sl in lay.W.items():
        iota = (sl.stop - sl.start) // m
        eq = "(37)" if q == 1 else "(64)" if q == n else "(46)" if q == 2 else "(55)"
        for l in range(1, m + 1):
            for k in range(1, iota + 1):
                out.append((sl.start + (l - 1) * iota + k - 1, f"W_{q}[{l},{k}]",
                            f"Ŵ_{{i{l}}}^{q}, rule {k}: RBF network weight of output {l}, subsystem {q}, "
                            f"adaptive law {eq}"))
    for q, sl in lay.alpha_bar.items():
        for l in range(1, m + 1):
            out.append((sl.start + l - 1, f"alpha_bar_{q}[{l}]",
                        f"ᾱ_i^{q}, component {l}: dynamic surface filter state of (19) (filters the virtual "
                        f"control α_i^{q})"))
    out.sort()
    if [k for k, _, _ in out] != list(range(lay.size)):
        raise ValueError("codegen: the internal-state layout does not cover xi")
    return [(name, desc) for _, name, desc in out]


def _dependencies(fun: ca.Function, n_measured: int) -> list[list[tuple[int, int]]]:
    """Per component of u: the (input, component) pairs of the measured inputs it structurally depends on."""
    ins = [ca.SX.sym(fun.name_in(k), fun.sparsity_in(k)) for k in range(fun.n_in())]
    u = fun.call(ins)[0]
    deps: list[list[tuple[int, int]]] = [[] for _ in range(u.numel())]
    for k in range(n_measured):
        if ins[k].numel() == 0:
            continue
        sp = ca.jacobian(u, ins[k]).sparsity()
        for row, col in zip(*sp.get_triplet()):
            deps[row].append((k, col))
    return deps


def controller_fmu(gen: Generated, design: Design, agent: int) -> FmuSpec:
    """The controller FMU of ``agent`` (1-based) of the generated project ``gen``, see the module docstring.

    Parameters
    ----------
    gen : Generated
    design : Design
    agent : int
        i, 1-based.

    Returns
    -------
    FmuSpec

    Raises
    ------
    ValueError
        The agent's neighbours or pinning do not fit its distinct controller (an internal inconsistency).
    """
    from mascot.symbolic.closed_loop import leader_function

    spec = gen.spec
    i = int(agent)
    cs = spec.controllers[spec.agent_ctrl[i - 1] - 1]
    ctrl = cs.controller
    n, m, s = spec.n, spec.m, spec.s
    nb = [j + 1 for j in spec.col[spec.row_ptr[i - 1]:spec.row_ptr[i]]]
    A = np.asarray(design.graph.adjacency, dtype=float)
    h_i = float(design.graph.pinning[i - 1])
    pinned = h_i > 0
    if pinned != ctrl.pinned or len(nb) != len(ctrl.neighbours):
        raise ValueError(f"codegen: agent {i}'s neighbours or pinning do not fit controller {cs.index}")
    units = _units(design)
    ux = units[0] if units else (None,) * n
    uu = units[1] if units else None
    x0 = [np.asarray(a.initial_state, dtype=float).ravel() for a in design.agents]
    yd0 = np.asarray(leader_function(design)(0.0), dtype=float).ravel()
    v = _Vars()
    names: list[list[str]] = [[], [], []]  # the input variables of x, xn, yd, in component order
    v.block("X")
    for q in range(1, n + 1):
        for l in range(1, m + 1):
            names[0].append(f"x[{q},{l}]")
            v.real(names[0][-1], "input", "continuous", f"x_{i}^{q}, component {l}: agent {i}'s own state, "
                   f"subsystem {q} of plant (1)", start=float(x0[i - 1][(q - 1) * m + l - 1]), unit=ux[q - 1])
    v.block("XN")
    for j in nb:
        for l in range(1, m + 1):
            names[1].append(f"y_{j}[{l}]")
            v.real(names[1][-1], "input", "continuous", f"y_{j} = x_{j}^1, component {l}: output of neighbour "
                   f"agent {j} (a_{i}{j} = {A[i - 1, j - 1]:g}), enters z_{i}^1 of (16)", start=float(x0[j - 1][l - 1]),
                   unit=ux[0])
    v.block("YD")
    if pinned:
        for l in range(1, m + 1):
            names[2].append(f"yd[{l}]")
            v.real(names[2][-1], "input", "continuous", f"y^d(t), component {l}: the leader's output (agent {i} is "
                   f"pinned, h_{i} = {h_i:g}), enters z_{i}^1 of (16)", start=float(yd0[l - 1]), unit=ux[0])
    deps = _dependencies(ctrl.function, 3 if pinned else 2)
    v.block("U")
    for l in range(1, s + 1):
        v.real(f"u[{l}]", "output", "continuous", f"u_{i}, component {l}: control input of agent {i}, law (63), at the "
               "inputs set now and the internal state xi (to be held over the next communication step)",
               initial="calculated", unit=uu, depends=tuple(names[k][c] for k, c in sorted(deps[l - 1])))
    v.block("XI")
    for name, desc in _layout_names(ctrl.layout, n, m):
        v.real(name, "local", "continuous", desc + "; advanced by the controller's update at each fmi2DoStep",
               initial="calculated")
    info = next(c["update"] for c in gen.manifest["controllers"] if c["index"] == cs.index)
    h_max = info.get("h_max") or 0.0
    sz = {k: f"FMU_MAX(1, FMU_MAX({cs.name}_SZ_{k}, FMU_MAX({cs.name}_init_SZ_{k}, {cs.name}_step_SZ_{k})))"
          for k in ("ARG", "RES", "IW", "W")}
    xn0 = [c_double(x0[j - 1][l]) for j in nb for l in range(m)]
    body = f"""#include "{naming.ctrl_file(cs.index)}.h"
/* agent {i}: controller {cs.index} of mascot_agent.h (agents {agent_ranges(cs.agents, dash='-')}), neighbours
 * {', '.join(map(str, nb)) or 'none'} (increasing j: the order of xn){', pinned' if pinned else ''} */
#define FMU_CTRL {cs.name}
#define FMU_CTRL_INIT {cs.name}_init
#define FMU_CTRL_STEP {cs.name}_step
#define FMU_CTRL_NAME "{cs.name}"
#define FMU_CTRL_INIT_NAME "{cs.name}_init"
#define FMU_CTRL_STEP_NAME "{cs.name}_step"
#define FMU_NX {n * m}
#define FMU_NXN {len(nb) * m}
#define FMU_M {m}
#define FMU_PINNED {1 if pinned else 0}
#define FMU_NYD {m if pinned else 0}
#define FMU_NXI {cs.nxi}
#define FMU_NU {s}
#define FMU_MAX(a, b) ((a) > (b) ? (a) : (b))
#define FMU_SZ_ARG {sz['ARG']}
#define FMU_SZ_RES {sz['RES']}
#define FMU_SZ_IW {sz['IW']}
#define FMU_SZ_W {sz['W']}
/* the update's RK4 stability limit 2.785 / |lambda| at the design's initial state (0: no internal modes) */
#define FMU_H_MAX {c_double(h_max)}
{v.macros()}
static const casadi_real fmu_x_start[FMU_NX] = {c_table([c_double(x) for x in x0[i - 1]])};
static const casadi_real fmu_xn_start[FMU_NXN > 0 ? FMU_NXN : 1] = {c_table(xn0)};
static const casadi_real fmu_yd_start[FMU_M] = {c_table([c_double(x) for x in yd0])};"""
    identifier = f"{spec.prefix}_controller_{i}"
    guid = _guid(gen, "controller", i)
    used = {x.unit for x in v.items if x.unit}
    stem = naming.ctrl_file(cs.index)
    return FmuSpec(
        "controller", i, identifier, f"{naming.c_identifier(design.name)}_controller_{i}.fmu", guid,
        f"{design.name}: controller of agent {i}",
        f"Agent {i}'s distributed adaptive NN + HODO consensus controller of design {design.name}: laws (16)-(19), "
        f"(36)-(64), HODO (9)-(12) of {PAPER}. u_i from the inputs; the internal state advanced by the controller's "
        "discrete update (one RK4 step, inputs held) at each communication step.",
        tuple(v.items), tuple(_UNITS[u] for u in sorted(used)), (), _experiment(design, design.simulation.step),
        "fmu_controller.c", (f"{stem}.c", f"{stem}.h"), (stem,),
        _header(f"the controller of agent {i} of {naming.c_identifier(design.name)}", identifier, guid, body))
