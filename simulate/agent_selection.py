"""Which agents a figure draws, and the across-agent statistics that stand for all of them.

One rule for ``simulate`` and ``report`` (the sweep draws no per-agent figure): a person
can read a handful of curves, not a thousand.

* With N ≤ :data:`MAX_SHOWN` agents every agent is drawn.
* Otherwise at most :data:`MAX_SHOWN`: the first two pinned agents (b_i > 0, those that
  see the leader), the agents with the largest final tracking and consensus errors, the
  one with the smallest and the one with the median final tracking error (the lower
  median; each named with why it is shown: "pinned", "worst tracking", ...).
* ``--agents 3,17,250`` draws those, ``--agents all`` every agent.

For all N agents, :func:`agent_statistics` gives the percentiles across agents of the
final-window errors of :mod:`.metrics` and of the error norms over time
(:func:`error_bands`), which the summary figure draws as bands; both are computed from
every sample of the run, with :func:`numpy.percentile` (linear interpolation).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mascot.kernel.errors import UsageError
from mascot.design.values import describe

__all__ = ["MAX_SHOWN", "MAX_DRAWN", "PERCENTILES", "ShownAgent", "select_agents", "parse_agents", "error_bands",
           "agent_statistics"]

MAX_SHOWN = 5
"""Agents drawn by default when there are more (all of them up to this many)."""
MAX_DRAWN = 50
"""Agents ``--agents`` may ask to draw: the per-agent figures have a row per agent (1000 rows took
matplotlib over 13 minutes here); the summary figure covers every agent whatever is drawn."""
PERCENTILES = (0.0, 10.0, 50.0, 90.0, 100.0)
"""The across-agent percentiles of the summary (0 and 100: the best and the worst agent)."""
_MAX_DIGITS = 18  # more digits than any agent number (MAX_AGENTS) can have


@dataclass(frozen=True)
class ShownAgent:
    """Agent ``index`` (0-based; agent ``index + 1``) and why it is drawn."""

    index: int
    why: str

    def to_json(self) -> dict:
        return {"agent": self.index + 1, "why": self.why}


def parse_agents(text: str | None, n_agents: int, option: str = "--agents") -> list[int] | str | None:
    """``"all"``, or the 0-based indices of a comma-separated list of agent numbers (1..N).

    >>> parse_agents("3, 1", 4)
    [0, 2]
    >>> parse_agents("all", 4)
    'all'
    >>> parse_agents("²", 4)
    Traceback (most recent call last):
    ...
    mascot.kernel.errors.UsageError: --agents: expected agent numbers 1..4 separated by commas, or 'all'; found '²'
    """
    if text is None:
        return None
    if text.strip().lower() == "all":
        if n_agents > MAX_DRAWN:  # work estimated up front: a row per agent
            raise UsageError(f"'all' would draw {n_agents} agents, a row each; at most {MAX_DRAWN} (a list of "
                             "agents, or none: the default draws five and the summary figure covers all)",
                             option=option)
        return "all"
    out = set()
    for part in text.split(","):
        part = part.strip()
        if not (part.isascii() and part.isdigit()):  # isdigit alone takes '²' and other digits int() refuses
            raise UsageError(f"expected agent numbers 1..{n_agents} separated by commas, or 'all'; "
                             f"found {describe(part)}", option=option)
        i = int(part) if len(part) <= _MAX_DIGITS else None  # int() refuses over 4300 digits
        if i is None or not 1 <= i <= n_agents:
            raise UsageError(f"agent {describe(part) if i is None else i} does not exist: the design has agents "
                             f"1..{n_agents}", option=option)
        out.add(i - 1)
    if len(out) > MAX_DRAWN:
        raise UsageError(f"{len(out)} agents would be drawn, a row each; at most {MAX_DRAWN}", option=option)
    return sorted(out)


def select_agents(tracking_final: np.ndarray, consensus_final: np.ndarray, pinning: np.ndarray,
                  requested: Sequence[int] | str | None = None, limit: int = MAX_SHOWN) -> tuple[ShownAgent, ...]:
    """The agents to draw (module notes), in index order.

    Parameters
    ----------
    tracking_final, consensus_final : ndarray (N,)
        Final-window errors per agent (:class:`~.metrics.Metrics`); NaN counts as worst.
    pinning : ndarray (N,)
        The leader's pinning weights b_i.
    requested : list of int, "all" or None
        From :func:`parse_agents`.
    limit : int
        At most this many by default.
    """
    N = len(tracking_final)
    if requested == "all" or (requested is None and N <= limit):
        return tuple(ShownAgent(i, "all agents" if requested is None else "requested") for i in range(N))
    if requested is not None:
        return tuple(ShownAgent(i, "requested") for i in requested)
    why: dict[int, list[str]] = {}
    for i in [int(i) for i in np.flatnonzero(np.asarray(pinning) > 0)[:2]]:
        why.setdefault(i, []).append("pinned")
    track = np.where(np.isfinite(tracking_final), tracking_final, np.inf)
    cons = np.where(np.isfinite(consensus_final), consensus_final, np.inf)
    why.setdefault(int(np.argmax(track)), []).append("worst tracking")
    why.setdefault(int(np.argmax(cons)), []).append("worst consensus")
    why.setdefault(int(np.argmin(track)), []).append("best tracking")
    order = np.argsort(track, kind="stable")
    why.setdefault(int(order[(len(order) - 1) // 2]), []).append("median tracking")
    return tuple(ShownAgent(i, ", ".join(w)) for i, w in sorted(why.items())[:limit])


def error_bands(errors: np.ndarray, percentiles: Sequence[float] = PERCENTILES) -> np.ndarray:
    """Percentiles across agents of max_j |e_ij(t)| per sample: shape (len(percentiles), K).

    ``errors`` has shape (K, N, m) (samples, agents, components).
    """
    norm = np.abs(errors).max(axis=2)
    return np.percentile(norm, list(percentiles), axis=1)


def agent_statistics(tracking_final: np.ndarray, consensus_final: np.ndarray,
                     percentiles: Sequence[float] = PERCENTILES) -> dict:
    """The across-agent percentiles of the final errors, and which agents are the best and worst."""
    def stats(v: np.ndarray) -> dict:
        v = np.asarray(v, dtype=float)
        finite = v[np.isfinite(v)]
        q = np.percentile(finite, list(percentiles)) if finite.size else np.full(len(percentiles), np.nan)
        return {"percentiles": list(percentiles), "values": [float(x) for x in q],
                "worst_agent": int(np.argmax(np.where(np.isfinite(v), v, np.inf))) + 1,
                "best_agent": int(np.argmin(np.where(np.isfinite(v), v, np.inf))) + 1,
                "non_finite": int(v.size - finite.size)}

    return {"agents": int(len(tracking_final)), "tracking_final": stats(tracking_final),
            "consensus_final": stats(consensus_final)}
