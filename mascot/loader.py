"""Reading a design file: TOML -> validated structure -> resolved :class:`Design`.

:func:`load_design` is the one entry point. It never evaluates text from the file:
expressions go through the whitelisting parser of :mod:`mascot.symbolic.expressions`.
Errors are :class:`~mascot.errors.DesignError` naming the file and the key path.
"""

from __future__ import annotations

import hashlib
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from pydantic import BaseModel

from .design import (
    AgentSpec,
    AnalysisSpec,
    Design,
    GraphSpec,
    NetworkSpec,
    ObserverSpec,
    SimulationSpec,
    SystemSpec,
)
from .errors import DesignError
from .schema import DesignModel, validate_document
from .symbolic.expressions import parse_vector
from .symbolic.models import build_model, expression_names
from .values import as_gain, as_number, as_subsystem_list, describe, per_subsystem
from .verify.claims import KNOWN_CLAIMS
from .verify.lemma4 import validate_graph

__all__ = ["load_design", "loads_design", "DEFAULT_DESIGN", "MAX_FILE_BYTES", "default_design_text"]

#: The embedded default design: the paper's Section IV example.
DEFAULT_DESIGN = "jin2023_uav.toml"
#: Design files larger than this are refused before parsing.
MAX_FILE_BYTES = 5_000_000


def default_design_text() -> str:
    """The text of the embedded default design (``examples/jin2023_uav.toml``)."""
    return resources.files("mascot.data").joinpath(DEFAULT_DESIGN).read_text(encoding="utf-8")


def load_design(path: str | Path | None = None) -> Design:
    """Load and resolve a design file.

    Parameters
    ----------
    path : str or Path, optional
        The TOML file. ``None`` loads the embedded paper example.

    Returns
    -------
    Design

    Raises
    ------
    DesignError
        Missing, unreadable, non-UTF-8, non-TOML or invalid files.
    """
    if path is None:
        return loads_design(default_design_text(), source=f"<embedded: {DEFAULT_DESIGN}>")
    p = Path(path)
    source = str(path)
    if not p.exists():
        raise DesignError("no such file", source=source)
    if p.is_dir():
        raise DesignError("is a directory, expected a design file (.toml)", source=source)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise DesignError(f"file is {size} bytes, more than the limit of {MAX_FILE_BYTES}", source=source)
        data = p.read_bytes()
    except OSError as exc:
        raise DesignError(f"cannot read: {exc.strerror or exc}", source=source) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"not UTF-8 text (byte {exc.start})", source=source) from None
    return loads_design(text, source=source)


def loads_design(text: str, source: str = "<string>") -> Design:
    """Resolve a design from its TOML text; see :func:`load_design`."""
    try:
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"not valid TOML: {exc}") from None
        except RecursionError:
            raise DesignError("not valid TOML: nested too deeply") from None
        model = validate_document(document)
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return _Resolver(model, source, sha).design()
    except DesignError as exc:
        raise exc.with_source(source) from None


class _Merged:
    """A per-agent section: global keys overridden by the agent's, with origins."""

    def __init__(self, name: str, agent: int, glob: BaseModel | None, local: BaseModel | None):
        self.values: dict[str, Any] = {}
        self.keys: dict[str, str] = {}
        self.name = name
        for prefix, section in ((name, glob), (f"agents[{agent}].{name}", local)):
            if section is not None:
                for k, v in section.model_dump(exclude_none=True).items():
                    self.values[k] = v
                    self.keys[k] = f"{prefix}.{k}"
        self.present = glob is not None or local is not None

    def get(self, k: str, default: Any = None) -> Any:
        return self.values.get(k, default)

    def key(self, k: str) -> str:
        return self.keys.get(k, f"{self.name}.{k}")

    def require(self, k: str) -> Any:
        if k not in self.values:
            raise DesignError("missing required key", key=self.key(k))
        return self.values[k]


class _Resolver:
    """Resolve a validated :class:`DesignModel` against its own dimensions."""

    def __init__(self, model: DesignModel, source: str, sha: str):
        self.m_ = model
        self.source = source
        self.sha = sha
        sysm = model.system
        self.N, self.n, self.m = sysm.agents, sysm.order, sysm.dim
        self.s = sysm.inputs if sysm.inputs is not None else self.m

    # -- whole design -------------------------------------------------------------
    def design(self) -> Design:
        system = self._system()
        graph = self._graph()
        leader = self._leader(system)
        if len(self.m_.agents) != self.N:
            raise DesignError(
                f"expected {self.N} [[agents]] entries (system.agents = {self.N}), found {len(self.m_.agents)}",
                key="agents",
            )
        agents = tuple(self._agent(i, system) for i in range(1, self.N + 1))
        sim = self.m_.simulation
        if sim.step > sim.t_final:
            raise DesignError(f"step {sim.step:g} is longer than t_final = {sim.t_final:g}", key="simulation.step")
        claims = self._claims()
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
        )

    def _system(self) -> SystemSpec:
        sysm = self.m_.system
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
        build_model(spec.model, self.n, self.m, self.s, spec.parameters, F, G, key="system")
        return spec

    def _by_q(self, table: Mapping[str, Any] | None, key: str) -> list[tuple[int, Any]]:
        if table is None:
            raise DesignError(f"missing required table (model = \"expressions\" needs entries 1..{self.n})", key=key)
        want = [str(q) for q in range(1, self.n + 1)]
        extra = sorted(set(table) - set(want))
        if extra:
            raise DesignError(f"unknown subsystem {extra[0]!r} (expected 1..{self.n})", key=f"{key}.{extra[0]}")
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
            out.append(v if isinstance(v, str) else repr(v))
        return out

    def _graph(self) -> GraphSpec:
        g = self.m_.graph
        rows = g.adjacency
        if len(rows) != self.N or any(len(r) != self.N for r in rows):
            raise DesignError(
                f"expected an N x N matrix with N = system.agents = {self.N}, found {len(rows)} rows of lengths "
                f"{sorted({len(r) for r in rows})}",
                key="graph.adjacency",
            )
        if len(g.pinning) != self.N:
            raise DesignError(f"expected {self.N} values (one per agent), found {len(g.pinning)}", key="graph.pinning")
        A = np.array(rows, dtype=float)
        h = np.array(g.pinning, dtype=float)
        validate_graph(A, h)
        return GraphSpec(A, h)

    def _leader(self, system: SystemSpec) -> tuple[str, ...]:
        texts = self._texts(self.m_.leader.output, self.m, "leader.output")
        t = ca.SX.sym("t")
        parse_vector(texts, scalars={"t": t, **system.parameters}, vectors={}, key="leader.output", length=self.m)
        return tuple(texts)

    # -- one agent ----------------------------------------------------------------
    def _agent(self, i: int, system: SystemSpec) -> AgentSpec:
        a = self.m_.agents[i - 1]
        at = f"agents[{i}]"
        n, m = self.n, self.m
        params = {**system.parameters, **a.parameters}
        model = build_model(system.model, n, m, self.s, params, system.F, system.G, key="system")
        if len(a.initial_state) != n * m:
            raise DesignError(
                f"expected n*m = {n}*{m} = {n * m} values (x^1 then x^2 ...), found {len(a.initial_state)}",
                key=f"{at}.initial_state",
            )
        t = ca.SX.sym("t")
        terms: dict[str, dict[int, tuple[str, ...]]] = {}
        for what, with_t in (("uncertainty", False), ("disturbance", True)):
            table: dict[int, tuple[str, ...]] = {}
            for name, texts in getattr(a, what).items():
                key = f"{at}.{what}.{name}"
                q = self._q_key(name, key)
                texts = self._texts(texts, m, key)
                scalars = {**params, **({"t": t} if with_t else {})}
                parse_vector(texts, scalars=scalars, vectors=expression_names(model.x, q), key=key, length=m)
                table[q] = tuple(texts)
            terms[what] = table

        ctrl = _Merged("controller", i, self.m_.controller, a.controller)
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

        observer = self._observer(_Merged("observer", i, self.m_.observer, a.observer))
        network = self._network(_Merged("network", i, self.m_.network, a.network))
        analysis = self._analysis(_Merged("analysis", i, self.m_.analysis, a.analysis), observer, network)
        return AgentSpec(
            index=i,
            initial_state=np.array(a.initial_state, dtype=float),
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
        if not name.isdigit() or not 1 <= int(name) <= self.n:
            raise DesignError(f"expected a subsystem number 1..{self.n} as key, found {name!r}", key=key)
        return int(name)

    def _gains_per_q(self, value: Any, count: int, key: str, what: str) -> tuple[np.ndarray, ...]:
        """One SPD m x m gain per subsystem: a list of ``count`` gains, or one for all."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * count
        if not isinstance(value, list) or len(value) != count:
            found = f"a list of {len(value)}" if isinstance(value, list) else describe(value)
            raise DesignError(f"expected {count} gains ({what}), found {found}", key=key)
        return tuple(as_gain(v, self.m, f"{key}[{q + 1}]", spd=True) for q, v in enumerate(value))

    def _g_bounds(self, G: tuple[ca.SX, ...], given: Any, key: str, n: int) -> tuple[tuple[float, ...], tuple[bool, ...]]:
        """λ̄^q >= λ_max(G^q G^qT) (Assumption 3): computed where G^q is constant."""
        if given is not None and len(given) != n:
            raise DesignError(f"expected {n} values (λ̄^q, q = 1..n), found {len(given)}", key=key)
        bounds, computed = [], []
        for q in range(1, n + 1):
            Gq = G[q - 1]
            value = float("nan")
            if not ca.symvar(Gq):
                Gn = np.array(ca.evalf(Gq), dtype=float)
                lam = float(np.linalg.eigvalsh(Gn @ Gn.T).max())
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

    def _observer(self, sec: _Merged) -> ObserverSpec | None:
        if not sec.present:
            return None
        r = sec.require("order")
        subs = as_subsystem_list(sec.require("subsystems"), self.n, sec.key("subsystems"))
        if not subs:
            return None
        gains_in = sec.require("gains")
        if len(gains_in) != len(subs):
            raise DesignError(
                f"expected one list of r = {r} gains per observer subsystem ({len(subs)}), found {len(gains_in)}",
                key=sec.key("gains"),
            )
        gains: dict[int, tuple[np.ndarray, ...]] = {}
        for j, (q, row) in enumerate(zip(subs, gains_in)):
            key = f"{sec.key('gains')}[{j + 1}]"
            if len(row) != r:
                raise DesignError(f"expected r = {r} gains k^{{{q}1}}..k^{{{q}{r}}}, found {len(row)}", key=key)
            gains[q] = tuple(as_gain(g, self.m, f"{key}[{ell + 1}]") for ell, g in enumerate(row))
        return ObserverSpec(int(r), subs, gains)

    def _network(self, sec: _Merged) -> NetworkSpec | None:
        if not sec.present:
            return None
        subs = as_subsystem_list(sec.require("subsystems"), self.n, sec.key("subsystems"))
        if not subs:
            return None
        c = sec.require("centers")
        if isinstance(c, dict):
            low = as_number(c["low"], sec.key("centers") + ".low")
            high = as_number(c["high"], sec.key("centers") + ".high")
            if c["count"] > 1 and not high > low:
                raise DesignError(f"expected high > low, found low = {low:g}, high = {high:g}", key=sec.key("centers"))
            centers = np.linspace(low, high, int(c["count"]))
        else:
            if not c:
                raise DesignError("expected at least one centre", key=sec.key("centers"))
            centers = np.array([as_number(v, f"{sec.key('centers')}[{j + 1}]") for j, v in enumerate(c)])
        width = as_number(sec.require("width"), sec.key("width"), positive=True)
        gam = per_subsystem(sec.require("learning_gain"), subs, sec.key("learning_gain"))
        lam = per_subsystem(sec.require("leakage"), subs, sec.key("leakage"))
        return NetworkSpec(
            subsystems=subs,
            centers=centers,
            width=width,
            learning_gain={q: as_gain(v, self.m, self._sub_key(sec, "learning_gain", q), spd=True) for q, v in gam.items()},
            leakage={q: as_number(v, self._sub_key(sec, "leakage", q), positive=True) for q, v in lam.items()},
        )

    @staticmethod
    def _sub_key(sec: _Merged, name: str, q: int) -> str:
        return f"{sec.key(name)}.{q}" if isinstance(sec.get(name), dict) else sec.key(name)

    def _analysis(self, sec: _Merged, obs: ObserverSpec | None, net: NetworkSpec | None) -> AnalysisSpec:
        n = self.n
        obs_q = obs.subsystems if obs else ()
        net_q = net.subsystems if net else ()
        Q: dict[int, np.ndarray] = {}
        if obs:
            for q, v in per_subsystem(sec.get("Q", 1.0), obs_q, sec.key("Q")).items():
                Q[q] = as_gain(v, self.m * obs.order, self._sub_key(sec, "Q", q), spd=True)
        consts = {}
        for name in ("a", "b", "pi"):
            v = sec.get(name, 1.0)
            key = sec.key(name)
            if isinstance(v, list):
                if len(v) != n:
                    raise DesignError(f"expected a number or {n} numbers (q = 1..n), found {len(v)}", key=key)
                consts[name] = {q: as_number(x, f"{key}[{q}]", positive=True) for q, x in enumerate(v, start=1)}
            else:
                x = as_number(v, key, positive=True)
                consts[name] = {q: x for q in range(1, n + 1)}
        bounds = sec.get("bounds", {}) or {}
        bkey = sec.key("bounds")
        filt: dict[int, float] = {}
        if bounds.get("filter") is not None:
            v = bounds["filter"]
            vals = v if isinstance(v, list) else [v] * (n - 1)
            if len(vals) != n - 1:
                raise DesignError(f"expected a number or {n - 1} numbers (q = 1..n-1), found {len(vals)}",
                                  key=f"{bkey}.filter")
            filt = {q: as_number(x, f"{bkey}.filter", nonnegative=True) for q, x in enumerate(vals, start=1)}
        dist = self._bound_table(bounds.get("disturbance"), obs_q, f"{bkey}.disturbance")
        weight = self._bound_table(bounds.get("weight"), net_q, f"{bkey}.weight")
        return AnalysisSpec(Q=Q, a=consts["a"], b=consts["b"], pi=consts["pi"],
                            filter_bound=filt, disturbance_bound=dist, weight_bound=weight)

    @staticmethod
    def _bound_table(value: Any, subs: tuple[int, ...], key: str) -> dict[int, float]:
        if value is None:
            return {}
        return {q: as_number(v, key, nonnegative=True) for q, v in per_subsystem(value, subs, key).items()}

    def _claims(self) -> dict[str, float]:
        for name in self.m_.claims:
            if name not in KNOWN_CLAIMS:
                raise DesignError(f"unknown claim {name!r} (known: {', '.join(sorted(KNOWN_CLAIMS))})",
                                  key=f"claims.{name}")
        return dict(self.m_.claims)
