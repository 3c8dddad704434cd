"""The graph schedule of a switching design drawn with matplotlib: which graph is in force when."""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["draw_schedule"]


def draw_schedule(sw, horizon: float, path: Path) -> Path:
    """Draw the mode sequence of a :class:`~mascot.verify.switching.SwitchingCertificate` to ``path`` (PNG).

    One row per graph σ (labelled with its rate κ_σ), a bar over every interval it is in force
    (an open end drawn to ``horizon``), the switches as thin vertical lines; the title gives the
    dwell-time condition, ln μ/κ against the schedule's shortest dwell.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = list(sw.modes)
    fig, ax = plt.subplots(figsize=(6.2, 0.5 + 0.32 * len(modes)), dpi=200)
    for start, end, mode in sw.schedule:
        stop = horizon if not math.isfinite(end) else end
        ax.barh(mode, stop - start, left=start, height=0.55, color="#1f77b4", edgecolor="none")
    for start, _, _ in sw.schedule[1:]:
        ax.axvline(start, color="0.6", lw=0.4, zorder=0)
    ax.set_yticks([m.index for m in modes])
    ax.set_yticklabels([f"graph {m.index}: κ = {m.kappa:.3g}" for m in modes], fontsize=6)
    ax.set_ylim(0.4, len(modes) + 0.6)
    ax.invert_yaxis()
    ax.set_xlim(0, horizon)
    ax.set_xlabel("t (s)", fontsize=7)
    ax.tick_params(axis="x", labelsize=6)
    req = "—" if not math.isfinite(sw.required_dwell) else f"{sw.required_dwell:.3g} s"
    low = "—" if not math.isfinite(sw.min_dwell) else f"{sw.min_dwell:.3g} s"
    ax.set_title(f"μ = {sw.mu:.3g}, κ = {sw.kappa:.3g}: average dwell time needed ln μ/κ = {req}, "
                 f"shortest dwell {low}", fontsize=7)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    return Path(path)
