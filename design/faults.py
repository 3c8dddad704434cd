"""Faults a design can schedule: switching topology, lost agents, actuator limits, noise.

A design's ``[[faults]]`` entries each have a ``kind``, a ``start`` and an ``end`` (s,
``end`` may be omitted: until the end of the run) and the fields of their kind:

============================  ===================================================  =====================
kind                          fields                                               effect on [start, end)
============================  ===================================================  =====================
``link-loss``                 ``agents = [i, j]``                                  a_ij = a_ji = 0
``link-weight``               ``agents = [i, j]``, ``weight`` (> 0)                a_ij = a_ji = weight
``leader-loss``               ``agents = [i, ...]``                                h_i = 0
``dropout``                   ``agents = [i, ...]``, ``mode = "freeze"|"vanish"``  freeze: neighbours see
                                                                                   x_i^1(start); vanish:
                                                                                   every link of i is lost
``saturation``                ``agents`` (default all), ``limit`` (> 0)            |u_ik| <= limit
``rate-limit``                ``agents`` (default all), ``rate`` (> 0, 1/s)        |du_ik/dt| <= rate, through
                                                                                   an actuator state
``noise``                     ``agents`` (default all), ``std`` (>= 0), ``seed``   on every x the agent's
                                                                                   controller measures
``disturbance-step``          ``agents``, ``subsystem`` (q), ``value`` (m numbers) added to d_i^q
============================  ===================================================  =====================

Link faults act on existing edges only (a fault cannot create a link); in a directed
graph on the links between i and j that exist (one or both directions). Agents are
counted from 1. A rate limit acts through a first-order actuator state (time constant
``mascot.symbolic.closed_loop.ACTUATOR_TAU`` = 1 ms) whose slew is clipped to ±rate; the
agents it ever acts on carry that state for the whole run. This module validates the entries and derives the piecewise-constant
topology timeline that ``check`` evaluates Lemma 4 on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mascot.kernel.errors import DesignError
from mascot.kernel.limits import check_topologies
from .values import as_number, describe

__all__ = ["fault_notes", "Fault", "FAULT_KINDS", "parse_faults", "TopologyPhase", "topology_phases", "topology_at",
           "schedule_faults", "MAX_SWITCHES"]

#: kind -> (required fields, optional fields)
FAULT_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "link-loss": (("agents",), ()),
    "link-weight": (("agents", "weight"), ()),
    "leader-loss": (("agents",), ()),
    "dropout": (("agents",), ("mode",)),
    "saturation": (("limit",), ("agents",)),
    "rate-limit": (("rate",), ("agents",)),
    "noise": (("std",), ("agents", "seed")),
    "disturbance-step": (("agents", "subsystem", "value"), ()),
}
_COMMON = ("kind", "start", "end")
_TOPOLOGY = ("link-loss", "link-weight", "leader-loss", "dropout", "topology")


@dataclass(frozen=True)
class Fault:
    """One validated fault (agents counted from 1; ``end`` is ``inf`` when open)."""

    kind: str
    start: float
    end: float
    agents: tuple[int, ...]
    weight: float | None = None
    mode: str = "vanish"
    limit: float | None = None
    rate: float | None = None
    std: float = 0.0
    seed: int = 0
    subsystem: int | None = None
    value: tuple[float, ...] = field(default_factory=tuple)
    graph: tuple[tuple[tuple[float, ...], ...], tuple[float, ...]] | None = None
    """(A, h) of a ``topology`` entry, the graph of ``[[topologies]]`` a ``[switching]`` schedule puts in force."""
    label: str = ""

    def active(self, t: float) -> bool:
        """Whether the fault acts at time t (start <= t < end)."""
        return self.start <= t < self.end


def _agents(value: Any, N: int, key: str, count: int | None = None) -> tuple[int, ...]:
    if not isinstance(value, list) or not value:
        raise DesignError(f"expected a non-empty list of agent numbers in 1..{N}, found {describe(value)}", key=key)
    out = []
    for j, i in enumerate(value):
        if isinstance(i, bool) or not isinstance(i, int) or not 1 <= i <= N:
            raise DesignError(f"expected an agent number in 1..{N}, found {describe(i)}", key=f"{key}[{j + 1}]")
        if i in out:
            raise DesignError(f"agent {i} is listed twice", key=f"{key}[{j + 1}]")
        out.append(i)
    if count is not None and len(out) != count:
        raise DesignError(f"expected {count} agents, found {len(out)}", key=key)
    return tuple(out)


#: At most this many notes about one schedule (then a count of the rest).
MAX_NOTES = 10


def fault_notes(faults: Sequence[Fault], t_final: float) -> list[str]:
    """What a valid schedule probably did not mean: faults that never act, and overlaps decided by list order.

    * a fault starting at or after the horizon never acts;
    * two faults that set the same quantity at the same time (the same edge's weight, the
      same pinned agent's h_i, one agent's dropout, saturation, rate limit or noise)
      overlap: the later entry of the list is the one in force (for ``saturation``,
      ``rate-limit`` and ``noise`` of one agent; for an edge, ``link-loss`` and
      ``link-weight`` are applied in list order, so the later one wins).
    """
    notes = []
    for k, f in enumerate(faults, start=1):
        if f.start >= t_final:
            notes.append(f"faults[{k}]: starts at {f.start:g} s, at or after the horizon t_final = {t_final:g} s: "
                         "it never acts")

    def targets(f: Fault) -> set[tuple]:
        if f.kind in ("link-loss", "link-weight"):
            return {("edge", tuple(sorted(f.agents)))}
        if f.kind == "disturbance-step":
            return set()  # steps add: overlapping ones are a sum, not a conflict
        return {(f.kind if f.kind not in ("leader-loss", "dropout") else "topology", a) for a in f.agents}

    by_target: dict[tuple, list[int]] = {}
    for k, f in enumerate(faults, start=1):
        for target in targets(f):
            by_target.setdefault(target, []).append(k)
    pairs: dict[tuple[int, int], tuple] = {}
    for target, ks in by_target.items():  # within one target, in list order
        for a, k in enumerate(ks):
            f = faults[k - 1]
            for j in ks[:a]:
                g = faults[j - 1]
                if f.start < g.end and g.start < f.end and (k, j) not in pairs:
                    pairs[(k, j)] = target
    for (k, j), what in sorted(pairs.items()):
        f, g = faults[k - 1], faults[j - 1]
        where = f"the edge {what[1][0]}–{what[1][1]}" if what[0] == "edge" else f"agent {what[1]}"
        notes.append(f"faults[{k}] overlaps faults[{j}] on {where} during "
                     f"[{max(f.start, g.start):g}, {min(f.end, g.end):g}) s: faults[{k}], later in the list, "
                     "is the one in force")
    if len(notes) > MAX_NOTES:
        notes = notes[:MAX_NOTES] + [f"... and {len(notes) - MAX_NOTES} more such notes about [[faults]]"]
    return notes


def parse_faults(raw: Sequence[dict[str, Any]], *, N: int, n: int, m: int, adjacency: np.ndarray,
                 pinning: np.ndarray) -> tuple[Fault, ...]:
    """Validate ``[[faults]]`` against the design; errors name ``faults[k].field``."""
    out = []
    for k, entry in enumerate(raw, start=1):
        at = f"faults[{k}]"
        if not isinstance(entry, dict):
            raise DesignError(f"expected a table, found {describe(entry)}", key=at)
        kind = entry.get("kind")
        if kind not in FAULT_KINDS:
            raise DesignError(f"unknown fault kind {kind!r} (allowed: {', '.join(FAULT_KINDS)})", key=f"{at}.kind")
        required, optional = FAULT_KINDS[kind]
        for name in entry:
            if name not in (*_COMMON, *required, *optional):
                allowed = ", ".join((*_COMMON, *required, *optional))
                raise DesignError(f"unknown key {name!r} for a {kind} fault (allowed: {allowed})", key=f"{at}.{name}")
        for name in ("start", *required):
            if name not in entry:
                raise DesignError(f"missing required key for a {kind} fault", key=f"{at}.{name}")
        start = as_number(entry["start"], f"{at}.start", nonnegative=True)
        end = math.inf if entry.get("end") is None else as_number(entry["end"], f"{at}.end")
        if not end > start:
            raise DesignError(f"expected end > start = {start:g}, found {end:g}", key=f"{at}.end")
        agents = (_agents(entry["agents"], N, f"{at}.agents", 2 if kind in ("link-loss", "link-weight") else None)
                  if "agents" in entry else tuple(range(1, N + 1)))
        kw: dict[str, Any] = {}
        if kind in ("link-loss", "link-weight"):
            i, j = agents
            if adjacency[i - 1, j - 1] <= 0 and adjacency[j - 1, i - 1] <= 0:
                raise DesignError(f"agents {i} and {j} are not linked; link faults act on existing edges",
                                  key=f"{at}.agents")
            if kind == "link-weight":
                kw["weight"] = as_number(entry["weight"], f"{at}.weight", positive=True)
        if kind == "leader-loss":
            unpinned = [i for i in agents if pinning[i - 1] <= 0]
            if unpinned:
                raise DesignError(f"agent {unpinned[0]} has no leader link to lose (h_i = 0)", key=f"{at}.agents")
        if kind == "dropout":
            mode = entry.get("mode", "vanish")
            if mode not in ("freeze", "vanish"):
                raise DesignError(f"expected mode \"freeze\" or \"vanish\", found {describe(mode)}", key=f"{at}.mode")
            kw["mode"] = mode
        if kind == "saturation":
            kw["limit"] = as_number(entry["limit"], f"{at}.limit", positive=True)
        if kind == "rate-limit":
            kw["rate"] = as_number(entry["rate"], f"{at}.rate", positive=True)
        if kind == "noise":
            kw["std"] = as_number(entry["std"], f"{at}.std", nonnegative=True)
            seed = entry.get("seed", 0)
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise DesignError(f"expected a non-negative integer, found {describe(seed)}", key=f"{at}.seed")
            kw["seed"] = seed
        if kind == "disturbance-step":
            q = entry["subsystem"]
            if isinstance(q, bool) or not isinstance(q, int) or not 1 <= q <= n:
                raise DesignError(f"expected a subsystem number in 1..{n}, found {describe(q)}", key=f"{at}.subsystem")
            v = entry["value"]
            if not isinstance(v, list) or len(v) != m:
                raise DesignError(f"expected {m} numbers (one per component of d^q), found {describe(v)}",
                                  key=f"{at}.value")
            kw["subsystem"] = q
            kw["value"] = tuple(as_number(x, f"{at}.value[{c + 1}]") for c, x in enumerate(v))
        out.append(Fault(kind=kind, start=start, end=end, agents=agents, **kw))
    return tuple(out)


def topology_at(t: float, adjacency: np.ndarray, pinning: np.ndarray, faults: Sequence[Fault]) -> tuple[np.ndarray, np.ndarray]:
    """The graph (A, h) in force at time t under the topology faults."""
    A = np.array(adjacency, dtype=float)
    h = np.array(pinning, dtype=float)
    for f in faults:  # a [switching] schedule's graph first, the faults act on it
        if f.kind == "topology" and f.active(t):
            A, h = np.array(f.graph[0], dtype=float), np.array(f.graph[1], dtype=float)
    for f in faults:
        if f.kind not in _TOPOLOGY or not f.active(t) or f.kind == "topology":
            continue
        if f.kind == "link-loss":
            i, j = (a - 1 for a in f.agents)
            A[i, j] = A[j, i] = 0.0
        elif f.kind == "link-weight":  # the directions that exist (both, in an undirected graph)
            i, j = (a - 1 for a in f.agents)
            for r, c in ((i, j), (j, i)):
                if adjacency[r, c] > 0:
                    A[r, c] = f.weight
        elif f.kind == "leader-loss":
            h[[a - 1 for a in f.agents]] = 0.0
        elif f.kind == "dropout" and f.mode == "vanish":
            for a in f.agents:
                A[a - 1, :] = A[:, a - 1] = 0.0
    return A, h


@dataclass(frozen=True)
class TopologyPhase:
    """A time interval with one graph in force."""

    start: float
    end: float
    adjacency: np.ndarray
    pinning: np.ndarray


def topology_phases(adjacency: np.ndarray, pinning: np.ndarray, faults: Sequence[Fault],
                    t_final: float) -> list[TopologyPhase]:
    """The piecewise-constant topology over [0, t_final], fault-free graph first.

    The first entry is always the fault-free graph (with the interval it holds first, or
    an empty interval at 0 when a fault acts from t = 0); consecutive intervals with the
    same graph are merged.
    """
    cuts = sorted({0.0, t_final, *(x for f in faults if f.kind in _TOPOLOGY for x in (f.start, f.end)
                                    if 0.0 <= x <= t_final)})
    check_topologies(len(cuts), len(pinning))  # at most one N x N matrix per interval, and the fault-free one
    phases: list[TopologyPhase] = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        A, h = topology_at(a, adjacency, pinning, faults)
        if phases and np.array_equal(phases[-1].adjacency, A) and np.array_equal(phases[-1].pinning, h):
            phases[-1] = TopologyPhase(phases[-1].start, b, A, h)
        else:
            phases.append(TopologyPhase(a, b, A, h))
    base = np.array(adjacency, dtype=float), np.array(pinning, dtype=float)
    if not phases or not (np.array_equal(phases[0].adjacency, base[0]) and np.array_equal(phases[0].pinning, base[1])):
        phases.insert(0, TopologyPhase(0.0, 0.0, *base))
    return phases


#: A ``[switching]`` schedule may switch at most this many times over the horizon.
MAX_SWITCHES = 2000


def schedule_faults(graphs: Sequence[tuple[np.ndarray, np.ndarray]], switching: Any, t_final: float) -> tuple[Fault, ...]:
    """``[switching]`` as ``topology`` entries: graph k of ``graphs`` (0 is ``[graph]``) on each interval.

    ``times`` and ``sequence``: from ``times[k]`` on, graph ``sequence[k]`` is in force (until the next
    time; the last for good). ``random``: dwell times drawn from an exponential of mean
    ``mean_dwell`` (numpy's default generator seeded with ``seed``), starting in ``[graph]``, each
    next graph uniform among the others, up to ``t_final``. Every message names its key.
    """
    K = len(graphs) - 1
    if K < 1:
        raise DesignError("expected at least one [[topologies]] entry to switch to", key="switching")
    if (switching.random is None) == (switching.times is None):
        raise DesignError("expected either times (with sequence) or random", key="switching")
    if switching.random is not None:
        if switching.sequence is not None:
            raise DesignError("only used with times", key="switching.sequence")
        rng = np.random.default_rng(switching.random.seed)
        mean = as_number(switching.random.mean_dwell, "switching.random.mean_dwell", positive=True)
        times, seq, t, cur = [], [], 0.0, 0
        while True:
            t += float(rng.exponential(mean))
            if t >= t_final:
                break
            cur = int(rng.choice([k for k in range(K + 1) if k != cur]))
            times.append(t)
            seq.append(cur)
            if len(times) > MAX_SWITCHES:
                raise DesignError(f"mean_dwell = {mean:g} s switches more than {MAX_SWITCHES} times over "
                                  f"t_final = {t_final:g} s", key="switching.random.mean_dwell")
    else:
        if switching.sequence is None or len(switching.sequence) != len(switching.times):
            raise DesignError(f"expected one graph per time ({len(switching.times)}), found "
                              f"{'none' if switching.sequence is None else len(switching.sequence)}",
                              key="switching.sequence")
        if len(switching.times) > MAX_SWITCHES:
            raise DesignError(f"expected at most {MAX_SWITCHES} switches, found {len(switching.times)}",
                              key="switching.times")
        times = [as_number(x, f"switching.times[{k + 1}]", nonnegative=True) for k, x in enumerate(switching.times)]
        for k in range(1, len(times)):
            if not times[k] > times[k - 1]:
                raise DesignError(f"expected increasing times, found {times[k - 1]:g} then {times[k]:g}",
                                  key=f"switching.times[{k + 1}]")
        seq = []
        for k, s in enumerate(switching.sequence):
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= K:
                raise DesignError(f"expected a graph number in 0..{K} (0: [graph], k: the k-th [[topologies]]), "
                                  f"found {describe(s)}", key=f"switching.sequence[{k + 1}]")
            seq.append(s)
    out = []
    for k, (t0, s) in enumerate(zip(times, seq)):
        t1 = times[k + 1] if k + 1 < len(times) else math.inf
        if s == 0:
            continue
        A, h = graphs[s]
        out.append(Fault(kind="topology", start=float(t0), end=float(t1), agents=(),
                         graph=(tuple(map(tuple, np.asarray(A, float))), tuple(np.asarray(h, float))),
                         label=f"topologies[{s}]"))
    return tuple(out)
