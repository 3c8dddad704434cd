"""The summary figure of a sweep: a κ and feasibility map for a 2-key grid, histograms for Monte Carlo."""

from __future__ import annotations

import math
import threading
from pathlib import Path

from mascot.design.values import figure_text

from .cases import Case
from .sweep_file import SweepSpec

__all__ = ["summary_figure"]


def preload() -> threading.Thread:
    """Import matplotlib (0.3-0.4 s) in a thread, while the cases run; join it before :func:`summary_figure`."""
    def load() -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401

    thread = threading.Thread(target=load, name="mascot-figure-import", daemon=True)
    thread.start()
    return thread


def summary_figure(spec: SweepSpec, cases: list[Case], table: list[dict], path: Path) -> Path | None:
    """A feasibility/κ map for a 2-key numeric grid, metric histograms for monte-carlo; None otherwise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    keys = list(cases[0].values) if cases else []
    if spec.mode == "grid" and len(keys) == 2 and table:
        xs = sorted({r[keys[0]] for r in table if isinstance(r[keys[0]], float)})
        ys = sorted({r[keys[1]] for r in table if isinstance(r[keys[1]], float)})
        if not xs or not ys:
            return None
        K = np.full((len(ys), len(xs)), np.nan)
        F = np.full((len(ys), len(xs)), np.nan)
        for r in table:
            if r["kappa"] is not None and isinstance(r[keys[0]], float):
                K[ys.index(r[keys[1]]), xs.index(r[keys[0]])] = r["kappa"]
                F[ys.index(r[keys[1]]), xs.index(r[keys[0]])] = 1.0 if r["feasible"] else 0.0
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        from matplotlib.colors import SymLogNorm

        finite = K[np.isfinite(K)]
        wide = finite.size and np.nanmax(np.abs(finite)) > 100 * max(np.nanmin(np.abs(finite)), 1e-12)
        norm = SymLogNorm(linthresh=max(float(np.nanmin(np.abs(finite))), 1e-6), vmin=float(finite.min()),
                          vmax=float(finite.max())) if wide else None
        mesh = ax.pcolormesh(xs, ys, K, shading="nearest", cmap="viridis", norm=norm)
        fig.colorbar(mesh, ax=ax, label="κ (as printed)")
        if np.nanmax(np.nan_to_num(F, nan=0)) > 0 and np.nanmin(np.nan_to_num(F, nan=1)) < 1 and len(xs) > 1 \
                and len(ys) > 1:
            ax.contour(xs, ys, np.nan_to_num(F, nan=0), levels=[0.5], colors="white", linewidths=1.5)
        feas = [(r[keys[0]], r[keys[1]]) for r in table if r["feasible"]]
        if feas:
            ax.scatter(*zip(*feas), marker="o", s=12, facecolors="none", edgecolors="white", label="feasible")
            ax.legend(loc="upper right")
        ax.set_xlabel(figure_text(keys[0]))
        ax.set_ylabel(figure_text(keys[1]))
        ax.set_title(f"{figure_text(spec.name or 'sweep')}: κ and feasibility ({sum(bool(r['feasible']) for r in table)}"
                     f"/{len(table)} feasible)")
    elif spec.mode == "monte-carlo" and table:
        metrics = [m for m in ("kappa", "tracking_error_percent", "consensus_error_percent")
                   if any(r[m] is not None and math.isfinite(r[m]) for r in table)]
        same = {m: float(np.mean(vals)) for m in metrics  # a value every case shares is said, not drawn as one bar
                if _shared(vals := [r[m] for r in table if r[m] is not None and math.isfinite(r[m])])}
        if len(same) < len(metrics):  # something varies: draw that; otherwise every metric, as it is
            metrics = [m for m in metrics if m not in same]
        else:
            same = {}
        if not metrics:
            return None
        fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False)
        for ax, m in zip(axes[0], metrics):
            vals = [r[m] for r in table if r[m] is not None and math.isfinite(r[m])]
            ax.hist(vals, bins=min(30, max(5, len(vals) // 5)), color="C0")
            ax.xaxis.set_major_formatter(_tick_formatter(vals))
            ax.tick_params(axis="x", labelrotation=30)
            ax.set_xlabel(m)
            ax.set_ylabel("cases")
        diverged = sum(bool(r["diverged"]) for r in table)
        failed = sum(bool(r["error"]) for r in table)
        label = {"kappa": "κ (as printed)"}
        shared = "; ".join(f"{label.get(m, m)} = {v:.6g}" for m, v in same.items())
        fig.suptitle(f"{figure_text(spec.name or 'sweep')}: {len(table)} cases, {diverged} diverged, {failed} with an "
                     "error" + (f"\n{shared} in every case" if shared else ""))
    else:
        return None
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _shared(vals: list[float]) -> bool:
    """Whether the values are one value to 9 significant digits (a spread of rounding, not of the sweep)."""
    if not vals:
        return False
    lo, hi = min(vals), max(vals)
    return hi - lo <= 1e-9 * max(abs(lo), abs(hi), 1e-300)


def _tick_formatter(vals: list[float]):
    """Tick labels with the significant digits the spread of ``vals`` needs (3 to 8), never 14."""
    import numpy as np
    from matplotlib.ticker import FuncFormatter

    lo, hi = min(vals), max(vals)
    scale = max(abs(lo), abs(hi), 1e-300)
    digits = int(np.clip(math.ceil(-math.log10(max(hi - lo, 1e-300) / scale)) + 2, 3, 8))
    return FuncFormatter(lambda x, _pos: f"{x:.{digits}g}".replace("-", "\u2212"))

