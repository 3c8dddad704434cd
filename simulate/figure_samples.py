"""What the figures of a run draw, taken from every sample in one streamed pass.

A figure of a large network draws a handful of agents (:mod:`.agent_selection`) and, for
all of them, the across-agent bands of the error norms over time (:func:`.agent_selection.error_bands`).
:func:`figure_samples` takes exactly that from a run, chunk by chunk
(:func:`.trajectory.sample_chunks`): the drawn agents' y, z¹ and u at every sample, and the
bands computed from every agent at every sample (per sample, so any chunking gives the
same values). For the 1000-agent ring over 20 s this is a few megabytes, where the run
holds 1.44 GB; it is also what ``mascot simulate`` sends to its figure process.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .agent_selection import PERCENTILES, error_bands
from .trajectory import SimulationResult, sample_chunks

__all__ = ["FigureSamples", "figure_samples", "held_agents", "SERIES"]

#: The summary's two error series: name -> the final errors of :class:`~.metrics.Metrics` that rank the agents.
SERIES = {"tracking": "tracking_error_final", "consensus": "consensus_error_final"}


@dataclass(frozen=True)
class FigureSamples:
    """The samples the figures of one run draw.

    Attributes
    ----------
    result : SimulationResult
        The run restricted to ``agents``: y, z¹ (K, len(agents), m) and u of those agents at
        every sample, t and y^d as run, w with no columns and no audit samples.
    agents : tuple of int
        The run's agents (0-based) that ``result`` holds, increasing.
    n_agents : int
        The run's N.
    bands : dict
        ``"tracking"``, ``"consensus"``: the percentiles :data:`~.agent_selection.PERCENTILES`
        across all N agents of max_j |y_ij − y^d_j| and max_j |z¹_ij| per sample, shape
        (5, K); empty when not asked for.
    worst : dict
        The same keys: the agent (0-based) with the largest final error (non-finite counts as
        largest); it is among ``agents``.
    """

    result: SimulationResult
    agents: tuple[int, ...]
    n_agents: int
    bands: dict = field(default_factory=dict)
    worst: dict = field(default_factory=dict)

    def position(self, agent: int) -> int:
        """Where ``agent`` (0-based, of the run) is in :attr:`result`; ValueError when it is not held."""
        if int(agent) not in self.agents:
            raise ValueError(f"agent {int(agent) + 1} is not among the agents these samples hold "
                             f"({', '.join(str(a + 1) for a in self.agents)})")
        return self.agents.index(int(agent))


def _worst(final: np.ndarray) -> int:
    final = np.asarray(final, dtype=float)
    return int(np.argmax(np.where(np.isfinite(final), final, np.inf)))


def held_agents(result) -> tuple[int, list[int]]:
    """The run's N and the agents (0-based) ``result`` holds: every one of a SimulationResult, those of a
    :class:`FigureSamples` (what the figures draw when no agents are given)."""
    if isinstance(result, FigureSamples):
        return result.n_agents, list(result.agents)
    N = int(result.y.shape[1])
    return N, list(range(N))


def figure_samples(result: SimulationResult, agents: Sequence[int] | None = None, metrics=None) -> FigureSamples:
    """The :class:`FigureSamples` of ``result`` for the drawn ``agents`` (default: all).

    With ``metrics`` (the run's :class:`~.metrics.Metrics`) and fewer agents than the run
    has, the summary's bands and worst agents are added (the worst agents are then held
    too). Already :class:`FigureSamples`: returned as it is.
    """
    if isinstance(result, FigureSamples):
        return result
    K, N = result.y.shape[0], result.y.shape[1]
    shown = list(range(N)) if agents is None else [int(getattr(a, "index", a)) for a in agents]
    worst = {}
    summary = metrics is not None and len(shown) < N
    if summary:
        worst = {key: _worst(getattr(metrics, name)) for key, name in SERIES.items()}
    held = tuple(sorted(set(shown) | set(worst.values())))
    cols = list(held)
    y = np.empty((K, len(held), result.y.shape[2]))
    z1 = np.empty_like(y)
    u = np.empty((K, len(held), result.u.shape[2]))
    bands = {key: np.empty((len(PERCENTILES), K)) for key in SERIES} if summary else {}
    for part in sample_chunks(result.y, result.z1, result.u):
        yp, zp = np.asarray(result.y[part], dtype=float), np.asarray(result.z1[part], dtype=float)
        y[part], z1[part], u[part] = yp[:, cols], zp[:, cols], np.asarray(result.u[part], dtype=float)[:, cols]
        if summary:  # error_bands, per sample: the same values in any chunking
            d = np.asarray(result.yd[part], dtype=float)
            bands["tracking"][:, part] = error_bands(yp - d[:, None, :])
            bands["consensus"][:, part] = error_bands(zp)
    small = replace(result, w=np.zeros((K, 0)), y=y, z1=z1, u=u, yd=np.asarray(result.yd, dtype=float),
                    audit_samples=None)  # the figures draw no state: nothing of w is sent to their process
    return FigureSamples(small, held, N, bands, worst)
