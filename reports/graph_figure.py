"""The communication graph drawn with matplotlib: followers, edges, the leader, pins."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["draw_graph"]


def draw_graph(adjacency: np.ndarray, pinning: np.ndarray, path: Path, max_labels: int = 40) -> Path:
    """Draw the graph of a design to ``path`` (PNG, deterministic).

    Followers sit on a circle, numbered from 1; the virtual leader (node 0) sits outside
    it, top left, with a dashed arrow to every pinned agent, labelled h_i. A link both agents
    hear is a line; a one-way link (a_ij > 0, a_ji = 0: agent i receives from j) an arrow
    j → i. Edge labels show a_ij when not all weights are 1 (a two-way link of two weights:
    both, ``a_ij/a_ji``). Above ``max_labels`` agents labels are omitted.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    A = np.asarray(adjacency, dtype=float)
    h = np.asarray(pinning, dtype=float)
    N = A.shape[0]
    angle = np.pi / 2 - 2 * np.pi * np.arange(N) / N
    pos = np.c_[np.cos(angle), np.sin(angle)]
    fig, ax = plt.subplots(figsize=(1.8, 1.8), dpi=300)  # the size it is printed at: labels readable at 100 %
    labels = N <= max_labels
    unit = bool(np.all((A == 0) | (A == 1)))
    for i in range(N):
        for j in range(i + 1, N):
            if A[i, j] <= 0 and A[j, i] <= 0:
                continue
            if A[i, j] > 0 and A[j, i] > 0:
                ax.plot(*pos[[i, j]].T, color="0.35", lw=0.8, zorder=1)
                text = f"{A[i, j]:g}" if A[i, j] == A[j, i] else f"{A[i, j]:g}/{A[j, i]:g}"
            else:  # one way: the arrow points at the agent that receives
                to, frm = (i, j) if A[i, j] > 0 else (j, i)
                ax.annotate("", xy=pos[to], xytext=pos[frm], zorder=1,
                            arrowprops=dict(arrowstyle="-|>", color="0.35", lw=0.8, shrinkA=5, shrinkB=5,
                                            mutation_scale=6))
                text = f"{A[to, frm]:g}"
            if labels and not unit:
                mid = pos[[i, j]].mean(axis=0)
                ax.text(*mid, text, fontsize=5.5, ha="center", va="center", bbox=dict(fc="white", ec="none", pad=0.5))
    leader = np.array([-1.45, 1.45])
    for i in np.flatnonzero(h > 0):
        ax.annotate("", xy=pos[i], xytext=leader,
                    arrowprops=dict(arrowstyle="->", ls="--", color="tab:red", lw=0.8, shrinkA=6, shrinkB=6))
        if labels:
            ax.text(*(0.5 * (pos[i] + leader)), f"h = {h[i]:g}", fontsize=5.5, color="tab:red", ha="center",
                    bbox=dict(fc="white", ec="none", pad=0.5))
    ax.scatter(*pos.T, s=(110 if N <= 12 else 60) if labels else 8, color="tab:blue", zorder=2)
    ax.scatter(*leader, s=120 if labels else 20, color="tab:red", marker="s", zorder=2)
    if labels:
        for i in range(N):
            ax.text(*pos[i], str(i + 1), color="white", ha="center", va="center", fontsize=6.5 if N <= 12 else 4.5,
                    zorder=3)
        ax.text(*leader, "0", color="white", ha="center", va="center", fontsize=6.5, zorder=3)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_xlim(-1.7, 1.25)
    ax.set_ylim(-1.25, 1.7)
    fig.subplots_adjust(0, 0, 1, 1)
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    return path
