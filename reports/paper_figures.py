"""Figures of a closed-loop run, matching Figs. 3-15 of Jin et al. (2023), Section IV.

=====================================  ==========  ======================================
file                                   paper       content
=====================================  ==========  ======================================
``outputs.png``                        Fig. 3      y_i and the leader y^d, one panel per component
``tracking_error.png``                 Fig. 4      y_i - y^d
``consensus_error.png``                Fig. 5      z_i^1 of (16)
``control_input.png``                  Fig. 6      u_i, one panel per input
``compare_tracking.png``               Figs. 8-11  per drawn agent, max_j |y_ij - y^d_j| with (red,
                                                   solid) and without (blue, dashed) the observer:
                                                   whole run on a log scale, final window linear
``compare_consensus.png``              Figs. 12-15 the same for max_j |z_ij^1|
``agents_summary.png``                 —           when only some agents are drawn: every agent
                                                   as percentile bands and histograms
                                                   (:mod:`.agent_summary_figure`)
=====================================  ==========  ======================================

The agents drawn follow :func:`mascot.simulate.agent_selection.select_agents` (all of
them up to five). The paper's Figs. 8-15 are one figure per agent with linear axes, on
which the two curves overlap; here they are one row per agent, the whole run on a log
axis, where the observer's effect shows. (Fig. 7 of the paper has no caption in the
extracted text and is not reproduced.) Curves are decimated to a min/max envelope per
pixel column (:func:`.small_multiples.envelope`). Error figures can carry the claimed
bound ± (claim % x A) as dotted lines over the final window. Rendering is
deterministic: Agg canvas, fixed sizes and 150 dpi, no software/date metadata, a fixed
``svg.hashsalt``; the same run gives the same bytes.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path

import numpy as np

from mascot.design.values import figure_text
from .small_multiples import MODEL_LABELS, envelope

__all__ = ["write_figures", "warm_up", "FIGURES", "MODEL_LABELS", "DPI"]

FIGURES = ("outputs", "tracking_error", "consensus_error", "control_input", "compare_tracking", "compare_consensus",
           "agents_summary")
"""The figures :func:`write_figures` can write (file stems, in the order it draws them)."""

DPI = 150
_MAX_POINTS = 20000
_RC = {"svg.hashsalt": "mascot", "svg.fonttype": "path", "font.size": 9, "axes.grid": True,
       "grid.alpha": 0.3, "legend.fontsize": 8, "path.simplify": True}


def _save(fig, path: Path, formats: tuple[str, ...]) -> list[Path]:
    out = []
    for fmt in formats:
        p = path.with_suffix("." + fmt)
        meta = {"Software": None} if fmt == "png" else {"Date": None, "Creator": None} if fmt in ("svg", "pdf") else {}
        fig.savefig(p, format=fmt, dpi=DPI, metadata=meta)
        out.append(p)
    return out


def _agent_label(i: int, why: str) -> str:
    """``agent 7`` or ``agent 7 (worst tracking)`` when a selection says why it is drawn."""
    return f"agent {i + 1}" + (f" ({why})" if why and why not in ("all agents", "requested") else "")


def _unit(u: str) -> str:
    return f" ({u})" if u else ""


def _panels(path: Path, title: str, t: np.ndarray, panels: list, ylabels: list[str], formats,
            window: tuple[float, float] | None = None, bands: list | None = None,
            log_whole: bool = False) -> list[Path]:
    """One row per panel; with ``window``, a right column zooms on the final window.

    ``panels[j]``: list of (values, matplotlib kwargs); ``bands``: list of (bound, color, label).
    ``log_whole``: the values are magnitudes (≥ 0): the whole-run column on a log axis,
    the window from 0 with the + bound only.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cols = 1 if window is None else 2
    width, height = (8.0 if cols == 1 else 11.0), 1.9 * len(panels) + 0.9
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(panels), cols, sharex="col", squeeze=False,
                        gridspec_kw={"width_ratios": [2, 1][:cols]})
    fig.subplots_adjust(left=0.85 / width, right=1 - 0.2 / width, bottom=0.5 / height, top=1 - 0.55 / height,
                        hspace=0.22, wspace=0.18)  # fixed margins (inches): fast and deterministic
    fig.suptitle(title)
    sel = slice(None) if window is None else (t >= window[0])
    for j, lines in enumerate(panels):
        for c in range(cols):
            ax = axes[j, c]
            for values, style in lines:
                tt, vv = envelope(t if c == 0 else t[sel], values if c == 0 else values[sel])
                if log_whole and c == 0:
                    ax.semilogy(tt, np.where(vv > 0, vv, np.nan), **style)
                else:
                    ax.plot(tt, vv, **style)
            for bound, color, label in bands or []:
                if window is not None and bound is not None and np.isfinite(bound):
                    for sgn in ((1,) if log_whole else (1, -1)):
                        ax.hlines(sgn * bound, *window, colors=color, linestyles=":", linewidth=1.2,
                                  label=label if sgn == 1 else None)
        if log_whole and not any(np.any(np.asarray(v) > 0) for v, _ in lines):
            axes[j, 0].set_yscale("linear")
            axes[j, 0].text(0.5, 0.5, "0 on every sample", transform=axes[j, 0].transAxes, ha="center",
                            va="center")
        axes[j, 0].set_ylabel(ylabels[j])
        if cols == 2:
            finite = [b for b, _, _ in bands or [] if b is not None and np.isfinite(b)]
            top = max([*(float(np.max(np.abs(v[sel]))) for v, _ in lines), *finite, 1e-12])
            axes[j, 1].set_ylim(0.0 if log_whole else -1.1 * top, 1.1 * top)
            if window[1] > window[0]:
                axes[j, 1].set_xlim(*window)
    axes[-1, 0].set_xlabel("t (s)")
    if cols == 2:
        axes[0, 1].set_title("final window", fontsize=9)
        axes[-1, 1].set_xlabel("t (s)")
    axes[0, 0].legend(loc="upper right", ncol=min(len(panels[0]) + len(bands or []), 3))
    return _save(fig, path, formats)


def warm_up() -> None:
    """Draw a small figure with what the real ones use (a log axis, mathtext, a legend, dotted lines) into memory.

    matplotlib then loads its fonts and builds its mathtext parser and renderer here, once: about 0.4 s of the
    first real figure, which a process that draws later (``mascot simulate``'s figure process) takes while it
    would wait. Nothing of it is written, and the figures drawn after it are the same bytes.
    """
    import io

    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(2.0, 1.5), dpi=50)
        FigureCanvasAgg(fig)
        left, right = fig.subplots(1, 2)
        left.semilogy([0.0, 1.0], [1e-3, 1e2], label="$y^d$")
        left.set_ylabel("$|y - y^d|$")
        left.legend()
        right.plot([0.0, 1.0], [-1.0, 1.0])
        right.hlines(0.5, 0.0, 1.0, linestyles=":")
        fig.suptitle("$z_i^1$")
        fig.savefig(io.BytesIO(), format="png")


def write_figures(out_dir: str | Path, result, *, title: str, comparison=None, model: str | None = None,
                  bands: dict[str, float] | None = None, window: tuple[float, float] | None = None,
                  formats: tuple[str, ...] = ("png",), agents: Sequence | None = None, metrics=None,
                  only: Collection[str] | None = None) -> list[Path]:
    """Write the figures of ``result`` (and of the comparison with ``comparison``) to ``out_dir``.

    Parameters
    ----------
    out_dir : path
        An existing directory.
    result : SimulationResult or FigureSamples
        The run (with the observer, when ``comparison`` is given), or the samples of it the
        figures draw (:func:`mascot.simulate.figure_samples.figure_samples` of ``agents`` and
        ``metrics``: what ``mascot simulate`` sends to its figure process).
    title : str
        Names the design and variant; each figure adds what it shows.
    comparison : SimulationResult or FigureSamples, optional
        The same loop without the observer: adds Figs. 8-15.
    model : str, optional
        The design's model name, for component names and units (:data:`MODEL_LABELS`).
    bands : dict, optional
        ``{"tracking": e, "consensus": e, "network_only": e}``: absolute bounds drawn as
        ± dotted lines over ``window`` in the error figures (``network_only``: in the
        tracking comparisons).
    window : (float, float), optional
        The final window; error figures then get a zoomed column on it.
    formats : tuple of str
        File formats (``"png"``, ``"svg"``, ...).
    agents : sequence of ShownAgent or int, optional
        The agents drawn (0-based indices); default all (of FigureSamples: those it holds).
    metrics : Metrics, optional
        The run's metrics; with fewer ``agents`` than the run has, adds ``agents_summary.png``.
    only : collection of str, optional
        Write only these of :data:`FIGURES` (of those the arguments give); default all. The same
        figure has the same bytes whichever call (and process) draws it: ``mascot simulate`` shares
        them out between two processes.

    Returns
    -------
    list of Path
    """
    title = figure_text(title)  # the design name is user text, never mathtext
    wanted = set(FIGURES if only is None else only)
    if wanted - set(FIGURES):
        raise ValueError(f"write_figures: unknown figures {sorted(wanted - set(FIGURES))}; known: {', '.join(FIGURES)}")
    import matplotlib

    from mascot.simulate.figure_samples import figure_samples, held_agents

    out_dir, bands = Path(out_dir), bands or {}
    names, yu, uu = MODEL_LABELS.get(model or "", ((), "", ""))
    N, every = held_agents(result)
    shown = every if agents is None else [getattr(a, "index", a) for a in agents]
    samples = figure_samples(result, shown, metrics)  # the drawn agents only: one pass, small
    run = samples.result
    K, _, m = run.y.shape
    at = [samples.position(i) for i in shown]
    comp = [names[j] if j < len(names) else f"component {j + 1}" for j in range(m)]
    sl = slice(None, None, max(1, -(-K // _MAX_POINTS)))
    t = run.t[sl]
    why = {getattr(a, "index", a): getattr(a, "why", "") for a in (agents or ())}
    style = {k: {"color": f"C{n % 10}", "linewidth": 1.0, "label": _agent_label(i, why.get(i, ""))}
             for n, (i, k) in enumerate(zip(shown, at))}
    err = (run.y - run.yd[:, None, :])[sl]
    z1, y, u, yd = run.z1[sl], run.y[sl], run.u[sl], run.yd[sl]

    def fig(name, what, data, ylabel, units, rows, labels, leader=False, band=None):
        if name not in wanted:
            return []
        panels = [[(data[:, k, j], style[k]) for k in at]
                  + ([(yd[:, j], {"color": "k", "linestyle": "--", "linewidth": 1.2, "label": "leader $y^d$"})]
                     if leader else []) for j in range(rows)]
        ylabels = [f"{ylabel} {labels[j]}{_unit(units)}" for j in range(rows)]
        return _panels(out_dir / name, f"{title}: {what}", t, panels, ylabels, formats,
                       window if band is not None else None, [(bands.get(band), "0.3", "claimed bound")])

    of = "" if len(shown) == N else f", {len(shown)} of {N} agents"
    written: list[Path] = []
    with matplotlib.rc_context(_RC):
        written += fig("outputs", f"outputs $y_i$ and leader $y^d$ (Fig. 3){of}", y, "$y$", yu, m, comp, leader=True)
        written += fig("tracking_error", f"tracking errors $y_i - y^d$ (Fig. 4){of}", err, "$y - y^d$", yu, m, comp,
                       band="tracking")
        written += fig("consensus_error", f"consensus errors $z_i^1$ (Fig. 5){of}", z1, "$z^1$", yu, m, comp,
                       band="consensus")
        written += fig("control_input", f"control inputs $u_i$ (Fig. 6){of}", u, "$u$", uu, u.shape[2],
                       [f"input {k + 1}" for k in range(u.shape[2])])
        if comparison is not None and wanted & {"compare_tracking", "compare_consensus"}:
            written += _comparisons(out_dir, samples, figure_samples(comparison, samples.agents), title, shown, yu,
                                    bands, window, formats, wanted)
        if len(shown) < N and metrics is not None and "agents_summary" in wanted:
            from .agent_summary_figure import draw_agent_summary

            written.append(draw_agent_summary(out_dir / "agents_summary.png", samples, metrics, bands,
                                              title=title, dpi=DPI))
    return written


def _comparisons(out_dir, with_obs, without, title, shown, yu, bands, window, formats,
                 wanted=frozenset(FIGURES)) -> list[Path]:
    """compare_tracking.png and compare_consensus.png: one row per drawn agent (module notes).

    ``with_obs``, ``without``: the two runs' :class:`~mascot.simulate.figure_samples.FigureSamples`
    (``without`` holding at least the agents of ``with_obs``).
    """
    a_run, b_run = with_obs.result, without.result
    K = min(a_run.t.size, b_run.t.size)
    sl = slice(0, K, max(1, -(-K // _MAX_POINTS)))
    t = a_run.t[sl]
    red = {"color": "tab:red", "linewidth": 1.0, "label": "with HODO"}
    blue = {"color": "tab:blue", "linestyle": "--", "linewidth": 1.0, "label": "without HODO"}
    series = {
        "tracking": (lambda r, at: np.abs(r.y[sl][:, at] - r.yd[sl][:, None, :]).max(axis=2),
                     "max over components of $|y_i - y^d|$", "Figs. 8-11", "$|y - y^d|$",
                     [(bands.get("tracking"), "tab:red", "claimed bound, with HODO"),
                      (bands.get("network_only"), "tab:blue", "claimed bound, without HODO")]),
        "consensus": (lambda r, at: np.abs(r.z1[sl][:, at]).max(axis=2), "max over components of $|z_i^1|$",
                      "Figs. 12-15", "$|z^1|$", [(bands.get("consensus"), "tab:red", "claimed bound, with HODO")]),
    }
    written = []
    for key, (get, what, figs, ylabel, band) in series.items():
        if f"compare_{key}" not in wanted:
            continue
        a = get(a_run, [with_obs.position(i) for i in shown])
        b = get(b_run, [without.position(i) for i in shown])
        panels = [[(a[:, k], red), (b[:, k], blue)] for k in range(len(shown))]
        ylabels = [f"agent {i + 1}: {ylabel}{_unit(yu)}" for i in shown]
        written += _panels(out_dir / f"compare_{key}", f"{title}: {what} with and without the observer ({figs})",
                           t, panels, ylabels, formats, window, band, log_whole=True)
    return written
