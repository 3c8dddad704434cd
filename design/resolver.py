"""Resolving a validated design against its own dimensions: the :class:`Resolver` behind :func:`~.loader.loads_design`.

Every value is checked against n, m, s and N with the key path an error names; agents
whose values are equal resolve once (1000 agents cost one), the per-agent sections of
:mod:`.sections` included.
"""

from __future__ import annotations

import difflib
import math
import re
import warnings
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from mascot.kernel.errors import DesignError, MascotWarning
from mascot.kernel.limits import MAX_DERIVED
from .resolved import (AgentSpec, AnalysisSpec, Design, GraphSpec, NetworkSpec, ObserverSpec, SimulationSpec,
                       SystemSpec, agent_state_size)
from .faults import fault_notes, parse_faults, schedule_faults
from .graphs import build_adjacency, build_pinning
from .schema import DesignModel
from .expressions import MAX_LITERAL, check_name, parse_vector
from .agent_models import BUILTIN_MODELS, build_model, expression_names
from .values import as_gain, as_magnitude, as_number, as_numbers, describe, printable
from .claims import KNOWN_CLAIMS
from .graph_structure import graph_structure, validate_graph
from .sections import Merged, analysis_section, network_section, observer_section
from .size_limits import MAX_AGENTS, MAX_DIM, MAX_ORDER, MAX_STATE

__all__ = ["Resolver", "finite_at_start"]


def finite_at_start(expr: ca.SX, symbols: list[ca.SX], values: list, key: str, where: str) -> None:
    """Refuse expressions that are not finite where the simulation starts (NaN or inf at t = 0, x(0)).

    ``sqrt(-1 - t)``, ``log(t)``, ``acos(2 + t)`` parse but are NaN at t = 0: every
    simulation, metric and figure would be built on NaN.
    """
    f = ca.Function("f", [ca.vertcat(*[ca.vec(s) for s in symbols])], [expr])
    with np.errstate(all="ignore"):
        out = np.asarray(f(np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in values])), dtype=float).ravel()
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        raise DesignError(f"is {out[bad[0]]} {where}; a simulation must start from finite "
                          "values", key=f"{key}[{bad[0] + 1}]")



class Resolver:
    """Resolve a validated :class:`DesignModel` against its own dimensions."""

    def __init__(self, model: DesignModel, source: str, sha: str, text: str = ""):
        self.m_ = model
        self.source = source
        self.sha = sha
        self.text = text
        sysm = model.system
        self.N, self.n, self.m = sysm.agents, sysm.order, sysm.dim
        self.s = sysm.inputs if sysm.inputs is not None else self.m
        self._models: dict[tuple, Any] = {}
        self._memo: dict[tuple, Any] = {}  # identical agents resolve once (1000 agents cost one)

    # -- whole design -------------------------------------------------------------
    def design(self) -> Design:
        self._limits()
        system = self._system()
        graph = self._graph()
        leader = self._leader(system)
        self._entries = self._agent_entries()
        agents = tuple(self._agent(i, system) for i in range(1, self.N + 1))
        given = [a.analysis.graph_weight is not None for a in agents]
        if any(given):  # p_i of a digraph's V (docs/check.md §4f): every agent or none
            if not graph.one_way:
                raise DesignError("only a directed, non-symmetric graph uses it (a symmetric graph keeps the "
                                  "paper's V)", key="analysis.graph_weight")
            if not all(given):
                missing = next(a.index for a, g in zip(agents, given) if not g)
                raise DesignError(f"expected for every agent or for none; agent {missing} has none",
                                  key="analysis.graph_weight")
        state = sum(self._state_size(a) for a in agents)
        if state > MAX_STATE:
            raise DesignError(f"the closed loop has {state} states (x, observers, networks and filters of every "
                              f"agent), more than the limit of {MAX_STATE}", key="agents")
        sim = self.m_.simulation
        for name in ("t_final", "step"):  # the magnitudes every number of a design keeps (docs/limits.md)
            as_number(getattr(sim, name), f"simulation.{name}", positive=True)
        if sim.step > sim.t_final:
            raise DesignError(f"step {sim.step:g} is longer than t_final = {sim.t_final:g}", key="simulation.step")
        claims = self._claims()
        faults = parse_faults(self.m_.faults, N=self.N, n=self.n, m=self.m, adjacency=graph.adjacency,
                              pinning=graph.pinning) + self._schedule(graph, float(sim.t_final))
        for note in fault_notes(faults, float(sim.t_final)):
            warnings.warn(f"{self.source}: {note}", MascotWarning, stacklevel=2)
        return Design(
            name=self.m_.name,
            source=self.source,
            text_sha256=self.sha,
            system=system,
            graph=graph,
            leader=leader,
            agents=agents,
            simulation=SimulationSpec(float(sim.t_final), float(sim.step)),
            claims=claims,
            text=self.text,
            faults=faults,
        )

    def _agent_entries(self) -> list[tuple[str | None, Any]]:
        """Per agent: (the key of its [[agents]] entry or None, the entry or None).

        Without ``[agents_default]`` there must be exactly N entries, in order. With it,
        entries are optional: either N entries in order, or entries naming their agent
        with ``index = i`` (every entry then), the other agents taking the defaults.
        """
        entries = self.m_.agents
        defaults = self.m_.agents_default
        indexed = [e.index is not None for e in entries]
        out: list[tuple[str | None, Any]] = [(None, None)] * self.N
        if any(indexed):
            if not all(indexed):
                k = indexed.index(False) + 1
                raise DesignError("either every [[agents]] entry names its agent with index = i, or none does",
                                  key=f"agents[{k}].index")
            if defaults is None:
                raise DesignError("index = i needs [agents_default] for the agents not listed", key="agents")
            for k, e in enumerate(entries, start=1):
                if e.index > self.N:
                    raise DesignError(f"expected an agent number in 1..{self.N}, found {e.index}", key=f"agents[{k}].index")
                if out[e.index - 1][0] is not None:
                    raise DesignError(f"agent {e.index} is listed twice", key=f"agents[{k}].index")
                out[e.index - 1] = (f"agents[{k}]", e)
            return out
        if len(entries) == self.N:
            return [(f"agents[{k}]", e) for k, e in enumerate(entries, start=1)]
        if defaults is not None and not entries:
            return out
        raise DesignError(
            f"expected {self.N} [[agents]] entries (system.agents = {self.N}), found {len(entries)}"
            + ("; or name the agents that differ from [agents_default] with index = i" if defaults else ""),
            key="agents",
        )

    def _agent_field(self, i: int, name: str) -> tuple[Any, str]:
        """An agent's value of an [[agents]] key (entry, else [agents_default]) and its key path."""
        key, entry = self._entries[i - 1]
        if entry is not None and name in entry.model_fields_set and getattr(entry, name) is not None:
            return getattr(entry, name), f"{key}.{name}"
        d = self.m_.agents_default
        if d is not None and name in d.model_fields_set and getattr(d, name) is not None:
            value = getattr(d, name)
            if name == "initial_state" and value and isinstance(value[0], list):
                if len(value) != self.N:
                    raise DesignError(f"expected one list per agent ({self.N}) or one list for all, found "
                                      f"{len(value)} lists", key="agents_default.initial_state")
                return value[i - 1], f"agents_default.initial_state[{i}]"
            return value, f"agents_default.{name}"
        if name == "initial_state":
            raise DesignError(f"missing required key for agent {i}", key=f"{key or 'agents_default'}.initial_state")
        return {}, f"{key or 'agents_default'}.{name}"

    def _layers(self, i: int, name: str) -> list[tuple[str, Any]]:
        key, entry = self._entries[i - 1]
        d = self.m_.agents_default
        return [(name, getattr(self.m_, name)), (f"agents_default.{name}", getattr(d, name) if d else None),
                (f"{key}.{name}", getattr(entry, name) if entry is not None else None)]

    def _limits(self) -> None:
        """Refuse dimensions beyond the documented limits before building anything of that size."""
        for name, value, cap in (("agents", self.N, MAX_AGENTS), ("order", self.n, MAX_ORDER),
                                 ("dim", self.m, MAX_DIM), ("inputs", self.s, MAX_DIM)):
            if value > cap:
                raise DesignError(f"expected at most {cap} (the limit of mascot), found {value}", key=f"system.{name}")
        least = self.N * (2 * self.n - 1) * self.m  # x and the DSC filters alone
        if least > MAX_STATE:
            raise DesignError(f"N (2n - 1) m = {least} states (x and the filters alone), more than the limit of "
                              f"{MAX_STATE}", key="system")

    def _state_size(self, a: AgentSpec) -> int:
        """The closed-loop states of agent ``a`` (:func:`~.resolved.agent_state_size`)."""
        return agent_state_size(a, self.n, self.m)

    def _build_model(self, params: Mapping[str, float], F: tuple, G: tuple) -> Any:
        """:func:`build_model` once per distinct set of parameters (agents usually share one)."""
        memo = tuple(sorted(params.items()))
        if memo not in self._models:
            self._models[memo] = build_model(self.m_.system.model, self.n, self.m, self.s, params, F, G, key="system")
        return self._models[memo]

    def _parameters(self, params: Mapping[str, float], key: str) -> None:
        """Parameter names must be usable in expressions and not shadow t or the states x1..xn; values 0 or
        of magnitude 1e-12 ... 1e12 (:func:`~.values.as_magnitude`: an inertia of 1e-308 makes G overflow)."""
        for name, value in params.items():
            check_name(name, "parameter", f"{key}.{printable(name)}")
            if name == "t" or re.fullmatch(r"x[0-9]+", name):
                raise DesignError(f"parameter name '{name}' is reserved (t is time, x1..xn are the states)",
                                  key=f"{key}.{name}")
            as_magnitude(value, f"{key}.{name}")

    def _system(self) -> SystemSpec:
        sysm = self.m_.system
        if sysm.model != "expressions" and sysm.model not in BUILTIN_MODELS:
            allowed = sorted([*BUILTIN_MODELS, "expressions"])
            hint = difflib.get_close_matches(sysm.model, allowed, n=1)
            raise DesignError(f"unknown model {sysm.model!r}" + (f" (did you mean '{hint[0]}'?)" if hint else "")
                              + f"; allowed: {', '.join(allowed)}", key="system.model")
        self._parameters(sysm.parameters, "system.parameters")
        if self.s < self.m:
            raise DesignError(
                f"expected inputs >= dim = {self.m} (G^n must have a right inverse, Assumption 3), found {self.s}",
                key="system.inputs",
            )
        F: tuple = ()
        G: tuple = ()
        if sysm.model == "expressions":
            F = tuple(tuple(self._texts(v, self.m, f"system.F.{q}")) for q, v in self._by_q(sysm.F, "system.F"))
            G = tuple(
                tuple(tuple(self._texts(r, self.s if q == self.n else self.m, f"system.G.{q}[{j + 1}]"))
                      for j, r in enumerate(self._rows(v, f"system.G.{q}")))
                for q, v in self._by_q(sysm.G, "system.G")
            )
        else:
            for name in ("F", "G"):
                if getattr(sysm, name) is not None:
                    raise DesignError(f"only used with model = \"expressions\", found model = {sysm.model!r}",
                                      key=f"system.{name}")
        spec = SystemSpec(self.N, self.n, self.m, self.s, sysm.model, dict(sysm.parameters), F, G)
        self._build_model(spec.parameters, F, G)
        return spec

    def _by_q(self, table: Mapping[str, Any] | None, key: str) -> list[tuple[int, Any]]:
        if table is None:
            raise DesignError(f"missing required table (model = \"expressions\" needs entries 1..{self.n})", key=key)
        want = [str(q) for q in range(1, self.n + 1)]
        extra = sorted(set(table) - set(want))
        if extra:
            raise DesignError(f"unknown subsystem {extra[0]!r} (expected 1..{self.n})",
                              key=f"{key}.{printable(extra[0])}")
        missing = [q for q in want if q not in table]
        if missing:
            raise DesignError(f"missing entry for subsystem {missing[0]} (expected 1..{self.n})", key=key)
        return [(q, table[str(q)]) for q in range(1, self.n + 1)]

    @staticmethod
    def _rows(value: Any, key: str) -> list[Any]:
        if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
            raise DesignError(f"expected a matrix (a list of rows), found {describe(value)}", key=key)
        return value

    @staticmethod
    def _texts(value: Any, length: int, key: str) -> list[str]:
        """A list of ``length`` expressions; bare numbers become their text."""
        if not isinstance(value, list):
            raise DesignError(f"expected a list of {length} expressions, found {describe(value)}", key=key)
        if len(value) != length:
            raise DesignError(f"expected {length} expressions, found {len(value)}", key=key)
        out = []
        for j, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (str, int, float)):
                raise DesignError(f"expected an expression (a string) or a number, found {describe(v)}",
                                  key=f"{key}[{j + 1}]")
            if not isinstance(v, str) and not abs(v) <= MAX_LITERAL:
                raise DesignError(f"expected a finite number of magnitude at most {MAX_LITERAL:g}, found {describe(v)}",
                                  key=f"{key}[{j + 1}]")
            out.append(v if isinstance(v, str) else repr(v))
        return out

    def _graph(self) -> GraphSpec:
        g = self.m_.graph
        directed = bool(g.directed)
        A = build_adjacency(g, self.N, directed=directed)
        h = build_pinning(g.pinning, self.N)
        validate_graph(A, h, directed=directed)
        return GraphSpec(A, h, directed)

    def _schedule(self, graph: GraphSpec, t_final: float) -> tuple:
        """``[[topologies]]`` and ``[switching]`` as ``topology`` fault entries (:func:`.faults.schedule_faults`)."""
        tops, sw = self.m_.topologies, self.m_.switching
        if not tops and sw is None:
            return ()
        if sw is None:
            raise DesignError("[[topologies]] needs a [switching] schedule (times and sequence, or random)",
                              key="switching")
        graphs = [(graph.adjacency, graph.pinning)]
        for k, g in enumerate(tops, start=1):
            key = f"topologies[{k}]"
            try:
                A = build_adjacency(g, self.N, directed=graph.directed)
                h = graph.pinning if g.pinning is None else build_pinning(g.pinning, self.N)
                graph_structure(A, h, directed=graph.directed)  # reachability is the check's business: §5b
            except DesignError as exc:
                raise DesignError(exc.message, key=(exc.key or "graph").replace("graph", key, 1)) from None
            graphs.append((A, h))
        return schedule_faults(graphs, sw, t_final)

    def _leader(self, system: SystemSpec) -> tuple[str, ...]:
        texts = self._texts(self.m_.leader.output, self.m, "leader.output")
        t = ca.SX.sym("t")
        yd = parse_vector(texts, scalars={"t": t, **system.parameters}, vectors={}, key="leader.output", length=self.m)
        finite_at_start(yd, [t], [0.0], "leader.output", "at t = 0")
        return tuple(texts)

    # -- one agent ----------------------------------------------------------------
    def _agent(self, i: int, system: SystemSpec) -> AgentSpec:
        n, m = self.n, self.m
        own_params, params_key = self._agent_field(i, "parameters")
        self._parameters(own_params, params_key)
        params = {**system.parameters, **own_params}
        model = self._build_model(params, system.F, system.G)
        x0, x0_key = self._agent_field(i, "initial_state")
        if len(x0) != n * m:
            raise DesignError(
                f"expected n*m = {n}*{m} = {n * m} values (x^1 then x^2 ...), found {len(x0)}",
                key=x0_key,
            )
        x0 = as_numbers(x0, x0_key)  # |x| <= 1e12 as every number of a design
        t = ca.SX.sym("t")
        terms: dict[str, dict[int, tuple[str, ...]]] = {}
        for what, with_t in (("uncertainty", False), ("disturbance", True)):
            table: dict[int, tuple[str, ...]] = {}
            values, at_what = self._agent_field(i, what)
            for name, texts in values.items():
                key = f"{at_what}.{printable(name)}"
                q = self._q_key(name, key)
                texts = self._texts(texts, m, key)
                scalars = {**params, **({"t": t} if with_t else {})}
                memo = ("expr", tuple(texts), q, with_t, id(model))
                if memo not in self._memo:  # the expression and the t it was built with
                    self._memo[memo] = (parse_vector(texts, scalars=scalars, vectors=expression_names(model.x, q),
                                                     key=key, length=m), t)
                expr, t_expr = self._memo[memo]
                finite_at_start(expr, [t_expr, *model.x], [0.0, *np.reshape(x0, (n, m))], key,
                                 f"at t = 0 and the initial state of agent {i}")
                table[q] = tuple(texts)
            terms[what] = table

        ctrl = Merged("controller", self._layers(i, "controller"))
        k = as_number(ctrl.require("k"), ctrl.key("k"), positive=True)
        C = self._gains_per_q(ctrl.require("C"), n, ctrl.key("C"), "C_i^q, q = 1..n")
        if n >= 2:
            ups = self._gains_per_q(ctrl.require("filter_time_constants"), n - 1, ctrl.key("filter_time_constants"),
                                    "Υ_i^q, q = 1..n-1")
        else:
            if ctrl.get("filter_time_constants") not in (None, []):
                raise DesignError("n = 1 has no DSC filter; remove this key", key=ctrl.key("filter_time_constants"))
            ups = ()
        g_bounds, g_computed = self._g_bounds(model.G, ctrl.get("g_bounds"), ctrl.key("g_bounds"), n)

        observer = self._observer(Merged("observer", self._layers(i, "observer")))
        network = self._network(Merged("network", self._layers(i, "network")))
        analysis = self._analysis(Merged("analysis", self._layers(i, "analysis")), observer, network)
        return AgentSpec(
            index=i,
            initial_state=x0,
            parameters=params,
            uncertainty=terms["uncertainty"],
            disturbance=terms["disturbance"],
            k=k,
            C=C,
            Upsilon=ups,
            g_bounds=g_bounds,
            g_bounds_computed=g_computed,
            variant=ctrl.get("variant", "as-printed"),
            observer=observer,
            network=network,
            analysis=analysis,
        )

    def _q_key(self, name: str, key: str) -> int:
        if not (name.isascii() and name.isdigit()) or not 1 <= int(name) <= self.n:
            raise DesignError(f"expected a subsystem number 1..{self.n} as key, found {name!r}", key=key)
        return int(name)

    def _gains_per_q(self, value: Any, count: int, key: str, what: str) -> tuple[np.ndarray, ...]:
        """Memoised :meth:`_gains_per_q_resolve` (the first agent with a value reports its errors)."""
        memo = ("gains", repr(value), count)
        if memo not in self._memo:
            self._memo[memo] = self._gains_per_q_resolve(value, count, key, what)
        return self._memo[memo]

    def _gains_per_q_resolve(self, value: Any, count: int, key: str, what: str) -> tuple[np.ndarray, ...]:
        """One SPD m x m gain per subsystem: a list of ``count`` gains, or one for all."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * count
        if not isinstance(value, list) or len(value) != count:
            found = f"a list of {len(value)}" if isinstance(value, list) else describe(value)
            raise DesignError(f"expected {count} gains ({what}), found {found}", key=key)
        return tuple(as_gain(v, self.m, f"{key}[{q + 1}]", spd=True) for q, v in enumerate(value))

    def _g_bounds(self, G: tuple[ca.SX, ...], given: Any, key: str, n: int) -> tuple[tuple[float, ...], tuple[bool, ...]]:
        """Memoised :meth:`_g_bounds_resolve` (per model and given bounds)."""
        memo = ("g_bounds", id(G), repr(given), n)
        if memo not in self._memo:
            self._memo[memo] = self._g_bounds_resolve(G, given, key, n)
        return self._memo[memo]

    def _g_bounds_resolve(self, G: tuple[ca.SX, ...], given: Any, key: str, n: int) -> tuple[tuple[float, ...], tuple[bool, ...]]:
        """λ̄^q >= λ_max(G^q G^qT) (Assumption 3): computed where G^q is constant."""
        if given is not None and len(given) != n:
            raise DesignError(f"expected {n} values (λ̄^q, q = 1..n), found {len(given)}", key=key)
        bounds, computed = [], []
        for q in range(1, n + 1):
            Gq = G[q - 1]
            value = float("nan")
            if not ca.symvar(Gq):
                Gn = np.array(ca.evalf(Gq), dtype=float)
                with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, not printed
                    GGt = Gn @ Gn.T
                    lam = float(np.linalg.eigvalsh(GGt).max()) if np.isfinite(GGt).all() else math.inf
                if not (math.isfinite(lam) and lam <= MAX_DERIVED):
                    raise DesignError(f"λ_max(G^{q} G^{q}ᵀ) = {lam:.3g} (G^{q} has entries up to "
                                      f"{np.abs(Gn).max():.3g}), more than {MAX_DERIVED:g}: beyond what the analysis "
                                      "can certify (docs/limits.md)",
                                      key="system.parameters" if self.m_.system.model != "expressions"
                                      else f"system.G.{q}")
                rank = np.linalg.matrix_rank(Gn)
                if rank < self.m:
                    what = "invertible" if q < n else "of full row rank (a right inverse)"
                    raise DesignError(f"G^{q} must be {what} (Assumption 3); its rank is {rank} < {self.m}",
                                      key="system.model" if self.m_.system.model != "expressions" else f"system.G.{q}")
                value = lam
            if given is not None:
                user = as_number(given[q - 1], f"{key}[{q}]", positive=True)
                if np.isfinite(value) and user < value * (1 - 1e-12):
                    raise DesignError(
                        f"λ̄^{q} = {user:.10g} is below λ_max(G^{q} G^{q}ᵀ) = {value:.10g}; Assumption 3 needs "
                        "λ̄ >= λ_max (omit the key to use the computed value)",
                        key=f"{key}[{q}]",
                    )
                bounds.append(user)
                computed.append(False)
            else:
                needed = q < n
                if not np.isfinite(value) and needed:
                    raise DesignError(
                        f"G^{q} depends on the state, so λ̄^{q} >= sup λ_max(G^{q} G^{q}ᵀ) cannot be computed; "
                        f"give it here (a list of {n} values)",
                        key=key,
                    )
                bounds.append(value)
                computed.append(bool(np.isfinite(value)))
        return tuple(bounds), tuple(computed)

    def _observer(self, sec: Merged) -> ObserverSpec | None:
        """:func:`~.sections.observer_section`, once per distinct merged values."""
        memo = ("_observer", sec.present, repr(sorted(sec.values.items())))
        if memo not in self._memo:
            self._memo[memo] = observer_section(sec, self.n, self.m)
        return self._memo[memo]

    def _network(self, sec: Merged) -> NetworkSpec | None:
        """:func:`~.sections.network_section`, once per distinct merged values."""
        memo = ("_network", sec.present, repr(sorted(sec.values.items())))
        if memo not in self._memo:
            self._memo[memo] = network_section(sec, self.n, self.m)
        return self._memo[memo]

    def _analysis(self, sec: Merged, obs: ObserverSpec | None, net: NetworkSpec | None) -> AnalysisSpec:
        """:func:`~.sections.analysis_section`, once per distinct merged values and specs."""
        memo = ("analysis", repr(sorted(sec.values.items())), id(obs), id(net))
        if memo not in self._memo:
            self._memo[memo] = analysis_section(sec, self.n, self.m, obs, net)
        return self._memo[memo]

    def _claims(self) -> dict[str, float]:
        for name in self.m_.claims:
            if name not in KNOWN_CLAIMS:
                hint = difflib.get_close_matches(name, KNOWN_CLAIMS, n=1)
                raise DesignError(f"unknown claim {name!r}" + (f" (did you mean '{hint[0]}'?)" if hint else "")
                                  + f"; known: {', '.join(sorted(KNOWN_CLAIMS))}", key=f"claims.{printable(name)}")
        for name, value in self.m_.claims.items():  # a claimed number keeps the magnitudes of every number
            if not isinstance(value, bool):
                as_number(value, f"claims.{name}")
        return dict(self.m_.claims)
