"""The per-agent sections of a design: ``[observer]``, ``[network]`` and ``[analysis]``, merged and resolved.

Each of these sections can be given globally, in ``[agents_default]`` and per agent;
:class:`Merged` holds one agent's merged keys and where each came from (the key path
an error names), and :func:`observer_section`, :func:`network_section` and
:func:`analysis_section` resolve them against the dimensions n and m.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel

from mascot.kernel.errors import DesignError
from .resolved import AnalysisSpec, NetworkSpec, ObserverSpec
from .size_limits import MAX_OBSERVER_ORDER, MAX_RULES
from .values import as_gain, as_number, as_subsystem_list, per_subsystem

__all__ = ["Merged", "observer_section", "network_section", "analysis_section", "sub_key", "bound_table"]


class Merged:
    """A per-agent section: global keys, overridden by [agents_default]'s, then the agent's; with origins."""

    def __init__(self, name: str, layers: list[tuple[str, BaseModel | None]]):
        self.values: dict[str, Any] = {}
        self.keys: dict[str, str] = {}
        self.name = name
        for prefix, section in layers:
            if section is not None:
                for k, v in section.model_dump(exclude_none=True).items():
                    self.values[k] = v
                    self.keys[k] = f"{prefix}.{k}"
        self.present = any(section is not None for _, section in layers)

    def get(self, k: str, default: Any = None) -> Any:
        return self.values.get(k, default)

    def key(self, k: str) -> str:
        return self.keys.get(k, f"{self.name}.{k}")

    def require(self, k: str) -> Any:
        if k not in self.values:
            raise DesignError("missing required key", key=self.key(k))
        return self.values[k]


def observer_section(sec: Merged, n: int, m: int) -> ObserverSpec | None:
    """``[observer]`` merged for one agent: the HODO (9)-(12) of order r on its subsystems, the gains k^{q l}."""
    if not sec.present:
        return None
    r = sec.require("order")
    if r > MAX_OBSERVER_ORDER:
        raise DesignError(f"expected at most {MAX_OBSERVER_ORDER} (the limit of mascot), found {r}",
                          key=sec.key("order"))
    subs = as_subsystem_list(sec.require("subsystems"), n, sec.key("subsystems"))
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
        gains[q] = tuple(as_gain(g, m, f"{key}[{ell + 1}]") for ell, g in enumerate(row))
    return ObserverSpec(int(r), subs, gains)


def network_section(sec: Merged, n: int, m: int) -> NetworkSpec | None:
    """``[network]`` merged for one agent: the RBF networks (2)-(6) on its subsystems, centres, width, Γ, λ."""
    if not sec.present:
        return None
    subs = as_subsystem_list(sec.require("subsystems"), n, sec.key("subsystems"))
    if not subs:
        return None
    c = sec.require("centers")
    count = c["count"] if isinstance(c, dict) else len(c)
    if count > MAX_RULES:
        raise DesignError(f"expected at most {MAX_RULES} centres (rules ι, the limit of mascot), found {count}",
                          key=sec.key("centers") + (".count" if isinstance(c, dict) else ""))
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
        learning_gain={q: as_gain(v, m, sub_key(sec, "learning_gain", q), spd=True) for q, v in gam.items()},
        leakage={q: as_number(v, sub_key(sec, "leakage", q), positive=True) for q, v in lam.items()},
    )


def sub_key(sec: Merged, name: str, q: int) -> str:
    """The key path of subsystem q's value of ``name`` (a per-subsystem table or one value)."""
    return f"{sec.key(name)}.{q}" if isinstance(sec.get(name), dict) else sec.key(name)


def analysis_section(sec: Merged, n: int, m: int, obs: ObserverSpec | None,
                     net: NetworkSpec | None) -> AnalysisSpec:
    """``[analysis]`` merged for one agent: Q of (15), a, b, π, ρ_B and the bounds of M (77)."""
    obs_q = obs.subsystems if obs else ()
    net_q = net.subsystems if net else ()
    Q: dict[int, np.ndarray] = {}
    if obs:
        for q, v in per_subsystem(sec.get("Q", 1.0), obs_q, sec.key("Q")).items():
            Q[q] = as_gain(v, m * obs.order, sub_key(sec, "Q", q), spd=True)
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
    fw = sec.get("filter_weight", 1.0)  # ρ_B of (75), docs/check.md §4e
    if isinstance(fw, list):
        if len(fw) != n - 1:
            raise DesignError(f"expected a number or {n - 1} numbers (q = 1..n-1), found {len(fw)}",
                              key=sec.key("filter_weight"))
        filter_weight = {q: as_number(x, f"{sec.key('filter_weight')}[{q}]", positive=True)
                         for q, x in enumerate(fw, start=1)}
    else:
        x = as_number(fw, sec.key("filter_weight"), positive=True)
        filter_weight = {q: x for q in range(1, n)}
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
    dist = bound_table(bounds.get("disturbance"), obs_q, f"{bkey}.disturbance")
    weight = bound_table(bounds.get("weight"), net_q, f"{bkey}.weight")
    leader, rate = (None if bounds.get(k) is None else as_number(bounds[k], f"{bkey}.{k}", nonnegative=True)
                    for k in ("leader", "leader_rate"))
    unobserved_q = tuple(q for q in range(1, n + 1) if q not in obs_q)  # docs/check.md §4d
    unobserved = bound_table(bounds.get("unobserved"), unobserved_q, f"{bkey}.unobserved", partial=True)
    gw = sec.get("graph_weight")  # p_i of a directed graph's V, docs/check.md §4f
    graph_weight = None if gw is None else as_number(gw, sec.key("graph_weight"), positive=True)
    return AnalysisSpec(Q=Q, a=consts["a"], b=consts["b"], pi=consts["pi"],
                        filter_bound=filt, disturbance_bound=dist, weight_bound=weight, leader_bound=leader,
                        leader_rate_bound=rate, unobserved_bound=unobserved, filter_weight=filter_weight,
                        graph_weight=graph_weight)


def bound_table(value: Any, subs: tuple[int, ...], key: str, partial: bool = False) -> dict[int, float]:
    """Bounds per subsystem of ``subs``; ``partial``: a table may name only some of them."""
    if value is None:
        return {}
    if partial and isinstance(value, dict):
        full = {**{str(q): 0.0 for q in subs}, **value}  # keys checked by per_subsystem, values below
        given = set(value)
        return {q: as_number(v, f"{key}.{q}", nonnegative=True)
                for q, v in per_subsystem(full, subs, key).items() if str(q) in given}
    return {q: as_number(v, key, nonnegative=True) for q, v in per_subsystem(value, subs, key).items()}
