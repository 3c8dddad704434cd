"""``agents_summary.png``: every agent of a large network in one figure.

Drawn when the per-agent figures show only some agents (:mod:`mascot.simulate.agent_selection`):

* top row: per sample, the percentiles across agents of max_j |y_ij − y^d_j| (tracking)
  and max_j |z¹_ij| (consensus), as bands (min–max, 10–90 %) around the median on a log
  axis, with the worst agent's curve;
* bottom row: histograms of the final-window errors of :mod:`mascot.simulate.metrics`
  over the agents, with the claimed bound when there is one.

The statistics are those of :func:`~mascot.simulate.agent_selection.error_bands` and
:func:`~mascot.simulate.agent_selection.agent_statistics`, computed from every sample
(:func:`mascot.simulate.figure_samples.figure_samples`, one streamed pass over the run);
only the drawing is decimated (:func:`.decimate.envelope`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mascot.simulate.figure_samples import figure_samples

__all__ = ["draw_agent_summary"]


def _positive(v: np.ndarray) -> np.ndarray:
    return np.where(v > 0, v, np.nan)


def _columns(t: np.ndarray, v: np.ndarray, reduce, columns: int = 600) -> np.ndarray:
    """``v`` reduced per group of consecutive samples (at most ``columns`` groups): a band's outer edge."""
    K = t.size
    if K <= columns:
        return np.asarray(v, dtype=float)
    width = -(-K // columns)
    cols = K // width
    head = reduce(np.asarray(v[:cols * width], dtype=float).reshape(cols, width), axis=1)
    return head if cols * width == K else np.r_[head, reduce(np.asarray(v[cols * width:], dtype=float))]


def _histogram(ax, v: np.ndarray, bound: float | None) -> None:
    """The final errors over the agents: log-spaced bins when they span more than two decades;
    agents at exactly 0 (and non-finite ones) are counted in the title, not drawn."""
    finite = v[np.isfinite(v)]
    pos = finite[finite > 0]
    notes = []
    if finite.size - pos.size:
        notes.append(f"{finite.size - pos.size} at 0")
    if v.size - finite.size:
        notes.append(f"{v.size - finite.size} non-finite")
    if pos.size:
        lo, hi = float(pos.min()), float(pos.max())
        if hi > 100 * lo:
            ax.hist(pos, bins=np.geomspace(lo, hi, 31), color="tab:blue", alpha=0.7)
            ax.set_xscale("log")
        else:
            edges = np.linspace(lo, hi, 31) if hi > lo else np.array([lo * 0.95, hi * 1.05])
            ax.hist(pos, bins=edges, color="tab:blue", alpha=0.7)
    if bound is not None and np.isfinite(bound) and bound > 0:
        ax.axvline(bound, color="0.25", ls=":", lw=1.0, label="claimed bound")
        ax.legend(loc="upper right", frameon=False)
    if notes:
        ax.set_title("; ".join(notes), fontsize=7)


def draw_agent_summary(path: Path, result, metrics, bands: dict[str, float] | None = None,
                       title: str | None = None, width: float = 6.7, dpi: int = 200) -> Path:
    """Draw the figure of the module notes into ``path`` (PNG) and return it.

    Parameters
    ----------
    path : Path
        The file to write.
    result : SimulationResult or FigureSamples
        The run (all agents), or its samples for the figures with the bands
        (:func:`mascot.simulate.figure_samples.figure_samples` with ``metrics``).
    metrics : Metrics
        Its final-window metrics (:func:`mascot.simulate.metrics.compute_metrics`).
    bands : dict, optional
        ``{"tracking": e, "consensus": e}``: claimed absolute bounds.
    title : str, optional
        The design and variant (plain text).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .decimate import envelope

    bands = bands or {}
    samples = figure_samples(result, (), metrics)
    res = samples.result
    t = res.t
    series = [("tracking", "max_j |y_ij − yᵈ_j|", res.y - res.yd[:, None, :], metrics.tracking_error_final,
               bands.get("tracking")),
              ("consensus", "max_j |z¹_ij|", res.z1, metrics.consensus_error_final, bands.get("consensus"))]
    fig = Figure(figsize=(width, 4.6), dpi=dpi)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2, squeeze=False)
    N = samples.n_agents
    for c, (what, formula, err, final, bound) in enumerate(series):
        q = samples.bands[what]  # rows: 0, 10, 50, 90, 100 %
        ax = axes[0, c]
        tc = _columns(t, t, np.mean)
        ax.fill_between(tc, _positive(_columns(t, q[0], np.min)), _positive(_columns(t, q[4], np.max)),
                        color="tab:blue", alpha=0.18, lw=0, label="min–max")
        ax.fill_between(tc, _positive(_columns(t, q[1], np.min)), _positive(_columns(t, q[3], np.max)),
                        color="tab:blue", alpha=0.35, lw=0, label="10–90 %")
        ax.semilogy(*envelope(t, _positive(q[2])), color="tab:blue", lw=0.9, label="median")
        worst = samples.worst[what]
        ax.semilogy(*envelope(t, _positive(np.abs(err[:, samples.position(worst), :]).max(axis=1))),
                    color="tab:red", lw=0.8,
                    label=f"worst: agent {worst + 1}")
        ax.set_title(f"{what} error {formula}")
        ax.set_xlabel("t (s)")
        ax.legend(loc="lower right", ncol=2, frameon=False, fontsize=6.5)
        _histogram(axes[1, c], np.asarray(final, dtype=float), bound)
        axes[1, c].set_xlabel(f"final-window {what} error")
        axes[1, c].set_ylabel("agents")
    fig.suptitle((title + ": " if title else "") + f"all {N} agents")
    fig.subplots_adjust(left=0.09, right=0.99, top=0.87, bottom=0.1, hspace=0.5, wspace=0.25)
    fig.savefig(path, format="png", dpi=dpi, metadata={"Software": None})
    return path
