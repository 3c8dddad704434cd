"""What the generated code is made of: distinct controllers and plants, graph, layout.

:func:`network_spec` collects, for one design, variant and switch setting, everything
the generator needs and cross-checks it in one place (:func:`_make_consistent`): the
distinct controller Functions (agents whose controllers are identical share one, as
:func:`~mascot.symbolic.agent.controller_function` already does), the distinct plant
Functions (used by the simulator only; their plant-only parameters are a runtime input
``p``, :func:`~mascot.symbolic.plant.plant_parameters`), the leader, the neighbour lists as a
compressed sparse row (CSR) table and the offsets of every agent in the closed-loop
state w = [x_1; ξ_1; x_2; ξ_2; ...] of :func:`~mascot.symbolic.closed_loop.build_closed_loop`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from . import naming

__all__ = ["ControllerSpec", "PlantSpec", "CodegenSpec", "network_spec"]


@dataclass(frozen=True)
class ControllerSpec:
    """One distinct controller.

    Attributes
    ----------
    index : int
        c, 1-based, in order of the first agent that uses it.
    name : str
        Its C name (:func:`.naming.ctrl_name`).
    controller : AgentController
        From :func:`mascot.symbolic.agent.controller_function` (the first agent's).
    agents : tuple of int
        The agents (1-based) that run it.
    """

    index: int
    name: str
    controller: object
    agents: tuple[int, ...]

    @property
    def nxi(self) -> int:
        return self.controller.layout.size


@dataclass(frozen=True)
class PlantSpec:
    """One distinct plant (1): ``index``, C ``name``, the CasADi ``function``, its ``agents``."""

    index: int
    name: str
    function: ca.Function
    agents: tuple[int, ...]


@dataclass(frozen=True)
class CodegenSpec:
    """Everything generated for one design, variant and switch setting.

    Attributes
    ----------
    design, prefix : str
        The design name and the C prefix derived from it (:func:`.naming.prefix`).
    N, n, m, s : int
        Agents, order, output dimension, inputs per agent.
    controllers, plants : tuple
        The distinct :class:`ControllerSpec` / :class:`PlantSpec`.
    leader : casadi.Function
        ``(t) -> (yd)``.
    agent_ctrl, agent_plant : tuple of int
        Per agent (0-based position), its controller c / plant p (1-based).
    row_ptr, col : tuple of int
        CSR neighbour lists: agent i's neighbours (0-based, increasing j) are
        ``col[row_ptr[i]:row_ptr[i + 1]]``; ``len(col)`` is the number of edges.
    x_off, xi_off : tuple of int
        Offsets of x_i and ξ_i in w.
    p_names : tuple of tuple of str
        Per agent, the names of its plant's runtime parameters (input ``p``).
    p_off : tuple of int
        Offsets of each agent's runtime parameters in the simulator's parameter table
        (``N + 1`` entries; the last is the table's length).
    loop : ClosedLoop
        The CasADi closed loop the generated code reproduces (its w0, layout, signals).
    """

    design: str
    prefix: str
    N: int
    n: int
    m: int
    s: int
    controllers: tuple[ControllerSpec, ...]
    plants: tuple[PlantSpec, ...]
    leader: ca.Function
    agent_ctrl: tuple[int, ...]
    agent_plant: tuple[int, ...]
    row_ptr: tuple[int, ...]
    col: tuple[int, ...]
    x_off: tuple[int, ...]
    xi_off: tuple[int, ...]
    p_names: tuple[tuple[str, ...], ...]
    p_off: tuple[int, ...]
    loop: object

    @property
    def size(self) -> int:
        return self.loop.size

    @property
    def edges(self) -> int:
        return len(self.col)

    @property
    def np(self) -> int:
        """The length of the runtime parameter table (all agents)."""
        return self.p_off[-1]


def _distinct(objs: list) -> tuple[list[int], list[int]]:
    """(class index per item, first item of each class), classes by object identity."""
    firsts: list[int] = []
    ids: dict[int, int] = {}
    out = []
    for k, o in enumerate(objs):
        if id(o) not in ids:
            ids[id(o)] = len(firsts) + 1
            firsts.append(k)
        out.append(ids[id(o)])
    return out, firsts


def network_spec(design, variant: str | None = None, *, observer: bool = True, network: bool = True) -> CodegenSpec:
    """Collect the :class:`CodegenSpec` of ``design`` (``variant`` None: each agent's own)."""
    from mascot.symbolic.agent import controller_function
    from mascot.symbolic.closed_loop import build_closed_loop, leader_function
    from mascot.symbolic.laws import check_variant
    from mascot.symbolic.plant import plant_function, plant_parameters

    loop = build_closed_loop(design, variant, observer=observer, network=network)
    variants = [check_variant(variant) if variant is not None else a.variant for a in design.agents]
    ctrls = [controller_function(design, a, variant=v, observer=observer, network=network)
             for a, v in zip(design.agents, variants)]
    plants = [plant_function(design, a, runtime=True) for a in design.agents]
    p_names = tuple(plant_parameters(design, a) for a in design.agents)
    p_off = [0]
    for names in p_names:
        p_off.append(p_off[-1] + len(names))
    pre = naming.prefix(design.name)
    c_of, c_first = _distinct([c.function for c in ctrls])
    p_of, p_first = _distinct(plants)
    cspecs = tuple(ControllerSpec(c, naming.ctrl_name(pre, c), ctrls[k],
                                  tuple(i + 1 for i, cc in enumerate(c_of) if cc == c))
                   for c, k in enumerate(c_first, start=1))
    pspecs = tuple(PlantSpec(p, naming.plant_name(pre, p), plants[k],
                             tuple(i + 1 for i, pp in enumerate(p_of) if pp == p))
                   for p, k in enumerate(p_first, start=1))
    row_ptr, col = [0], []
    for c in ctrls:
        col += [j - 1 for j in c.neighbours]
        row_ptr.append(len(col))
    sysm = design.system
    leader = leader_function(design)
    spec = CodegenSpec(design.name, pre, len(design.agents), sysm.order, sysm.dim, sysm.inputs, cspecs, pspecs,
                       leader, tuple(c_of), tuple(p_of), tuple(row_ptr), tuple(col),
                       tuple(lay.x.start for lay in loop.layout), tuple(lay.x.stop for lay in loop.layout),
                       p_names, tuple(p_off), loop)
    _make_consistent(spec)
    return spec


def _make_consistent(spec: CodegenSpec) -> None:
    """Cross-check every dimension against the symbols; each message names the quantity."""
    nm, m, s = spec.n * spec.m, spec.m, spec.s

    def need(what: str, found, expected) -> None:
        if found != expected:
            raise ValueError(f"codegen: {what} is {found}, expected {expected}")

    need("leader output size", spec.leader.size_out(0), (m, 1))
    at = 0
    for i in range(spec.N):
        cs = spec.controllers[spec.agent_ctrl[i] - 1]
        f, deg = cs.controller.function, spec.row_ptr[i + 1] - spec.row_ptr[i]
        need(f"agent {i + 1} offset of x_i in w", spec.x_off[i], at)
        need(f"agent {i + 1} offset of xi_i in w", spec.xi_off[i], at + nm)
        at += nm + cs.nxi
        need(f"agent {i + 1} neighbour count", deg, len(cs.controller.neighbours))
        sizes = [nm, deg * m] + ([m] if cs.controller.pinned else []) + [cs.nxi]
        need(f"controller {cs.index} input sizes", [f.size1_in(k) for k in range(f.n_in())], sizes)
        need(f"controller {cs.index} output sizes", [f.size1_out(0), f.size1_out(1)], [s, cs.nxi])
        p = spec.plants[spec.agent_plant[i] - 1].function
        need(f"plant {spec.agent_plant[i]} input sizes", [p.size1_in(k) for k in range(p.n_in())],
             [1, nm, s, len(spec.p_names[i])])
        need(f"plant {spec.agent_plant[i]} output size", p.size1_out(0), nm)
    need("closed-loop state size", at, spec.size)
    need("runtime parameter offsets", len(spec.p_off), spec.N + 1)
    need("row_ptr length", len(spec.row_ptr), spec.N + 1)
    need("edges in the CSR table", len(spec.col), spec.row_ptr[-1])
    need("neighbour indices in range", all(0 <= j < spec.N for j in spec.col), True)
