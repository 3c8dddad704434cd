"""The report's counterexample: ``mascot report --refute`` runs :func:`mascot.simulate.refute.refute`.

Page 1 says per rate whether a state breaking (77) was found; the Theorem 1 section
shows V(τ) leaving the bound (78) when the closed loop is integrated from the refuting
state, and says plainly that "not refuted" is no proof.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


import numpy as np

from .mathfmt import num

__all__ = ["refute_section"]


def _figure(curve: tuple, kappa: float, path: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mascot.design.values import figure_text

    tau, V, bound = (np.asarray(a, dtype=float) for a in curve)
    over = V - bound
    above = np.flatnonzero(over > 0)
    if above.size:  # zoom on where V is above the bound: up to three times its last such sample
        keep = min(tau.size, max(12, 3 * int(above[-1]) + 3))
        tau, V, bound, over = tau[:keep], V[:keep], bound[:keep], over[:keep]
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6.4, 4.2), sharex=True)
    ax.plot(tau, V, color="C0", label="V(τ) along the closed loop from the state")
    ax.plot(tau, bound, color="C3", linestyle="--", label=f"bound (78), κ = {kappa:.4g}")
    ax.set_ylabel("V")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    ax.set_title(figure_text(title), fontsize=9)
    ax.legend(fontsize=8)
    bx.plot(tau, over, color="k", linewidth=1)
    bx.axhline(0.0, color="C3", linestyle="--", linewidth=1)
    bx.fill_between(tau, 0.0, over, where=over > 0, color="C3", alpha=0.3, label="V above the bound")
    bx.set_ylabel("V − bound")
    bx.set_xlabel("τ (s) after the refuting state")
    bx.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    bx.legend(fontsize=8)
    for a in (ax, bx):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def refute_section(design, work: Path, **options: Any) -> dict[str, Any]:
    """Run the search (``options`` as :func:`~mascot.simulate.refute.refute`); the section's data."""
    from mascot.simulate.refute import refute
    from mascot.simulate.trajectory import json_safe

    res = refute(design, **options)
    lines, figures = [], []
    for name, r in res.rates.items():
        label = "printed κ" if name == "printed" else "rigorous rate"
        if r.kappa is None or not r.kappa > 0:
            lines.append(f"{label}: not positive, nothing to refute.")
        elif r.refuted:
            e = r.errors
            lines.append(f"{label} {num(r.kappa)}: REFUTED at t = {num(r.t, 4)} s: V̇ + κV − M = {num(r.g, 4)} > 0 "
                         f"(V = {num(r.V, 4)}, V̇ = {num(r.Vdot, 4)}, M = {num(r.M, 4)} taken at that state; "
                         f"|X¹| = {num(e['X1'], 3)}, |z| = {num(e['z'], 3)}, |ε| = {num(e['epsilon'], 3)}, "
                         f"|W̃| = {num(e['W_tilde'], 3)}, D̃ᵀPD̃ = {num(e['D_tilde_P'], 3)}); integrating from it, V "
                         + ("leaves the bound (78)." if r.trajectory_confirms else "stays inside (78) on the horizons tried."))
            if r.curve is not None:
                f = _figure(r.curve, r.kappa, work / f"refute_{name}.png",
                            f"{design.name}: the {label} {r.kappa:.4g} refuted at t = {r.t:.4g} s")
                figures.append({"file": f.name, "caption": f"V from the state that refutes the {label}, against the "
                                                           "bound (78) that (77) would imply; below, V minus the "
                                                           "bound (shaded where V is above it)."})
        else:
            lines.append(f"{label} {num(r.kappa)}: {r.note} (not a proof).")
    headline = "; ".join(("refuted" if r.refuted else "not refuted" if r.kappa is not None and r.kappa > 0
                          else "not positive, nothing to refute") + f" ({k})" for k, r in res.rates.items())
    return {"headline": f"mascot refute, region R = {num(res.region)}, {res.samples} samples, {res.starts} IPOPT "
                        f"starts: {headline}.",
            "lines": lines, "figures": figures,
            "refuted": bool(res.refuted),
            "rates": json_safe({k: {f: v for f, v in r.to_json().items() if f != "state"} for k, r in res.rates.items()})}
