"""The Lyapunov audit drawn: V(t) and its parts, V̇(t) against the bound −κV + M."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mascot.design.values import figure_text
from .mathfmt import num
from .small_multiples import PAGE_WIDTH, envelope, symlog_ticks

__all__ = ["draw_lyapunov"]

_LABELS = {"V_consensus": r"$\frac{1}{2}X^T\mathcal{L}(\tilde L)X$", "V_z": r"$\sum\frac{1}{2}|z^q|^2$",
           "V_eps": r"$\sum\frac{1}{2}|\varepsilon^q|^2$", "V_W": r"$\sum\frac{1}{2}|\tilde W^q|^2$",
           "V_D": r"$\sum\tilde{\mathcal{D}}^TP\tilde{\mathcal{D}}$"}


def draw_lyapunov(audit, path: Path, title: str) -> Path:
    """Two panels: V and its components (log scale); V̇ and −κV + M per κ (symlog), violations shaded.

    Curves are decimated with :func:`.small_multiples.envelope`; the symlog axis is labelled
    by :func:`.small_multiples.symlog_ticks` (labels never overlap).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    t = audit.t
    fig = Figure(figsize=(PAGE_WIDTH, 3.9), dpi=200)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        ax1.semilogy(*envelope(t, np.where(audit.V > 0, audit.V, np.nan)), color="k", lw=1.4, label="$V$ (68)")
        for k, (name, v) in enumerate(audit.components.items()):
            ax1.semilogy(*envelope(t, np.where(v > 0, v, np.nan)), lw=0.9, color=f"C{k}",
                         label=_LABELS.get(name, figure_text(name)))
    ax1.set_ylabel("V and its parts")
    ax1.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)  # outside the data
    ax1.grid(True, alpha=0.3)
    ax1.set_title(figure_text(title), fontsize=9)  # the design name is user text, never mathtext
    ax2.plot(*envelope(t, audit.Vdot), color="k", lw=1.0, label=r"$\dot V$")
    styles = {"printed": ("tab:red", "--"), "rigorous": ("tab:blue", ":")}
    for c in audit.checks:
        color, ls = styles.get(c.label, ("0.5", "-"))
        ax2.plot(*envelope(t, c.bound), color=color, ls=ls, lw=1.2, label=rf"$-\kappa V + M$, {figure_text(c.label)}" + "\n" + f"κ = {num(c.kappa, 6)}")
        for a, b in c.intervals[:200]:
            ax2.axvspan(a, b if b > a else a + 1e-9, color=color, alpha=0.15, lw=0)
    finite = audit.Vdot[np.isfinite(audit.Vdot)]
    scale = float(np.median(np.abs(finite))) if finite.size else 1.0
    linthresh = max(scale, 1.0)
    ax2.set_yscale("symlog", linthresh=linthresh)
    shown = np.concatenate([finite, *(np.asarray(c.bound, dtype=float) for c in audit.checks)])
    symlog_ticks(ax2, shown, linthresh, max_ticks=3)
    ax2.set_ylabel(r"$\dot V$ and the bound")
    ax2.set_xlabel("t (s)")
    ax2.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax2.grid(True, alpha=0.3)
    fig.subplots_adjust(left=0.13, right=0.76, top=0.93, bottom=0.11, hspace=0.15)
    fig.savefig(path, metadata={"Software": None})
    return path
