"""The report's condensed simulation figures: small multiples, decimated to what a page shows.

Per run (a variant with and without the observer) three figures, each one text-width wide:

================  ==============  ================================================================
file              paper           content
================  ==============  ================================================================
``overview.png``  Figs. 3 and 6   row 1: y_i and y^d per component; row 2: u_i per input on a
                                  log-time axis (y on the leader's range)
``errors.png``    Figs. 4 and 5   tracking and consensus errors per component: the whole horizon
                                  on a log-time axis and the final window zoomed, with the bands
``observer.png``  Figs. 8-15      per agent, |with − without observer| of both errors on a log
                                  scale (the two curves overlap to the eye on linear axes)
================  ==============  ================================================================

Every curve is decimated with :func:`envelope`: per pixel column of the panel the first,
minimum, maximum and last sample, so peaks survive and a 20 001-sample run is drawn from
a few thousand points. Design names are passed through
:func:`mascot.design.values.figure_text` (never mathtext).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mascot.design.values import figure_text
from .decimate import envelope

__all__ = ["envelope", "report_figures", "symlog_ticks", "PAGE_WIDTH", "MODEL_LABELS", "REPORT_FIGURES"]

#: The figures :func:`report_figures` can draw (file stems, in print order).
REPORT_FIGURES = ("overview", "errors", "observer", "agents_summary")

#: Per built-in model: names of the output components, unit of y, unit of u.
MODEL_LABELS = {"quadrotor_attitude": (("φ", "θ", "ψ"), "rad", "N·m")}

#: The report's text width (inches): figures are drawn at the size they are printed.
PAGE_WIDTH = 6.7
_DPI = 200
_RC = {"font.size": 7, "axes.titlesize": 7, "axes.labelsize": 7, "xtick.labelsize": 6.5, "ytick.labelsize": 6.5,
       "legend.fontsize": 6.5, "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 0.9,
       "svg.hashsalt": "mascot", "path.simplify": True,
       "axes.formatter.use_mathtext": True}  # an axis offset reads ×10⁷, not 1e7


def symlog_ticks(ax, values: np.ndarray, linthresh: float, max_ticks: int = 3) -> None:
    """Put a symlog y axis's major ticks at 0 and ±10^k, at most ``max_ticks`` per sign.

    Decades are skipped evenly so two labels are never closer than the linear region's
    height; ±``linthresh`` itself is not labelled (it would sit on top of 0).
    """
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    top = float(np.max(np.abs(finite))) if finite.size else linthresh
    k0 = int(np.floor(np.log10(linthresh))) + 1
    k1 = max(k0, int(np.ceil(np.log10(max(top, linthresh)))))
    step = max(1, int(np.ceil((k1 - k0 + 1) / max_ticks)))
    decades = list(range(k1, k0 - 1, -step))[::-1]
    ticks = [0.0]
    if finite.size and finite.max() > linthresh:
        ticks += [10.0 ** k for k in decades]
    if finite.size and finite.min() < -linthresh:
        ticks += [-(10.0 ** k) for k in decades]
    ax.yaxis.set_major_locator(FixedLocator(sorted(ticks)))
    ax.yaxis.set_minor_locator(NullLocator())

    def label(x, _pos) -> str:
        if x == 0:
            return "0"
        k = int(round(np.log10(abs(x))))
        return ("−" if x < 0 else "") + f"$10^{{{k}}}$"

    ax.yaxis.set_major_formatter(FuncFormatter(label))


def _figure(rows: int, cols: int, height: float, sharex: bool = False):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(PAGE_WIDTH, height), dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, sharex="row" if sharex else False)
    return fig, axes


def _save(fig, path: Path) -> Path:
    fig.savefig(path, format="png", dpi=_DPI, metadata={"Software": None})
    return path


#: A log-time axis starts at this many output steps: its first decade then holds 90 samples,
#: so the early transient is drawn from data, not as straight segments between a few samples.
LOG_START_STEPS = 10


#: The early transient of a report run is re-run over this many output steps, sampled at every
#: integration step (``early`` of :func:`report_figures`): the log-time axes draw it from there.
EARLY_SAMPLES = 100


def _log_series(res, early, signal) -> tuple[np.ndarray, np.ndarray]:
    """(t, values) for a log-time axis: ``early`` (dense) up to its end, ``res`` after; one run without it.

    ``signal(result)`` gives the array to draw, time first. Without ``early`` the axis starts at
    :func:`_positive_time`; with it at LOG_START_STEPS integration steps.
    """
    if early is None or early.t.size < 2:
        pos = _positive_time(res.t)
        return res.t[pos], signal(res)[pos]
    a = (early.t >= LOG_START_STEPS * (early.t[1] - early.t[0]) * (1 - 1e-9))
    b = res.t > early.t[-1]
    return np.concatenate([early.t[a], res.t[b]]), np.concatenate([signal(early)[a], signal(res)[b]])


def _positive_time(t: np.ndarray) -> np.ndarray:
    """The samples drawn on a log-time axis: t ≥ LOG_START_STEPS output steps (t > 0 for very short runs)."""
    if t.size >= 100 * LOG_START_STEPS:  # a long run; a short one (one that diverged early) keeps every sample
        return t >= LOG_START_STEPS * (t[1] - t[0]) * (1 - 1e-9)
    return t > 0


def _band(ax, band: float, top: float) -> None:
    """The claimed bound ±band as a shaded band with its value written in the panel."""
    ax.axhspan(-band, band, color="tab:green", alpha=0.18, lw=0, label="claimed bound")
    for sgn in (1, -1):
        ax.axhline(sgn * band, color="tab:green", lw=0.6)
    if band < 0.03 * top:  # too narrow to see: say where it is
        ax.text(0.99, 0.04, f"claimed ±{band:.3g}".replace("-", "−"), transform=ax.transAxes, ha="right",
                va="bottom", fontsize=6, color="tab:green")


def _agent_styles(shown: list[int], numbers: list[int]) -> dict[int, dict]:
    """Per drawn position in the result, its colour and the label of its agent (0-based ``numbers``)."""
    return {i: {"color": f"C{k % 10}", "label": f"agent {n + 1}"} for k, (i, n) in enumerate(zip(shown, numbers))}


def _overview(path: Path, res, comp, yu, uu, shown: list[int], early=None, numbers: list[int] | None = None) -> Path:
    t, y, yd, u = res.t, res.y, res.yd, res.u
    m, s = y.shape[2], u.shape[2]
    cols = max(m, s)
    fig, axes = _figure(2, cols, 3.3)
    styles = _agent_styles(shown, shown if numbers is None else numbers)
    for j in range(cols):
        ax = axes[0, j]
        if j < m:
            for i in shown:
                ax.plot(*envelope(t, y[:, i, j]), **styles[i])
            ax.plot(*envelope(t, yd[:, j]), color="k", ls="--", lw=1.1, label="leader")
            ax.set_title(f"output {comp[j]}" + (f" ({yu})" if yu else ""))
            ax.set_xlabel("t (s)")
            lo, hi = float(np.nanmin(yd[:, j])), float(np.nanmax(yd[:, j]))
            pad = max(0.3 * (hi - lo), 0.1 * max(abs(lo), abs(hi)), 1e-6)
            data = y[:, shown, j]
            if not res.diverged and np.isfinite(data).all() and (data.min() < lo - pad or data.max() > hi + pad):
                ax.set_ylim(lo - pad, hi + pad)  # the leader's range: the agents' transient is in the errors figure
                ax.text(0.99, 0.97, "initial transient clipped", transform=ax.transAxes, ha="right", va="top",
                        fontsize=6, color="0.3")
        else:
            ax.set_visible(False)
        ax = axes[1, j]
        if j < s:
            tl, ul = _log_series(res, early, lambda r: r.u)
            vals = ul[:, shown, j]
            for i in shown:
                ax.plot(*envelope(tl, ul[:, i, j]), **styles[i])
            ax.set_xscale("log")
            finite = vals[np.isfinite(vals)]
            tail = np.abs(u[t >= 0.5 * t[-1]][:, shown, j])
            lin = max(float(np.nanmax(tail)) if tail.size else 1.0, 1e-6)
            if finite.size and np.nanmax(np.abs(finite)) > 100 * lin:
                ax.set_yscale("symlog", linthresh=lin)
                symlog_ticks(ax, finite, lin)
            ax.set_title(f"input {j + 1}" + (f" ({uu})" if uu else "") + ", log time")
            ax.set_xlabel("t (s), log scale")
        else:
            ax.set_visible(False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 8), frameon=False)
    fig.subplots_adjust(left=0.07, right=0.99, top=0.87, bottom=0.11, hspace=0.55, wspace=0.28)
    return _save(fig, path)


def _errors(path: Path, res, comp, yu, bands, window, shown: list[int], early=None,
            numbers: list[int] | None = None) -> Path:
    t = res.t
    series = [("tracking y − yᵈ", res.y - res.yd[:, None, :], bands.get("tracking")),
              ("consensus z¹", res.z1, bands.get("consensus"))]
    logs = [_log_series(res, early, lambda r: r.y - r.yd[:, None, :]), _log_series(res, early, lambda r: r.z1)]
    m = res.y.shape[2]
    fig, axes = _figure(4, m, 5.6)
    styles = _agent_styles(shown, shown if numbers is None else numbers)
    fin = (t >= window[0]) if window is not None else np.ones_like(t, dtype=bool)
    for r, (what, data, band) in enumerate(series):
        for j in range(m):
            ax = axes[2 * r, j]
            tl, dl = logs[r]
            for i in shown:
                ax.plot(*envelope(tl, dl[:, i, j]), **styles[i])
            ax.set_xscale("log")
            if r == 0:
                ax.set_title(comp[j] + (f" ({yu})" if yu else ""))
            ax = axes[2 * r + 1, j]
            for i in shown:
                ax.plot(*envelope(t[fin], data[fin, i, j]), **styles[i])
            top = float(np.nanmax(np.abs(data[fin][:, shown, j]))) if fin.any() else 1.0
            if band is not None and np.isfinite(band):
                top = max(top, band)
                top = top if np.isfinite(top) and top > 0 else 1.0
                _band(ax, band, top)
            top = top if np.isfinite(top) and top > 0 else 1.0
            ax.set_ylim(-1.15 * top, 1.15 * top)
    for r, (what, _, _) in enumerate(series):
        axes[2 * r, 0].set_ylabel(f"{what}\nwhole run (log t)")
        axes[2 * r + 1, 0].set_ylabel(f"{what}\nfinal window")
    for j in range(m):
        axes[-1, j].set_xlabel("t (s)")
        axes[0, j].set_xlabel("t (s), log scale")
    handles, labels = axes[1, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 8), frameon=False)
    fig.subplots_adjust(left=0.1, right=0.99, top=0.92, bottom=0.06, hspace=0.5, wspace=0.25)
    return _save(fig, path)


def _observer(path: Path, res, res0, agents: list[int], numbers: list[int] | None = None
              ) -> tuple[Path, list[dict[str, float]]]:
    """``agents``: the drawn positions in both results; ``numbers``: their agents (0-based; default the same)."""
    numbers = agents if numbers is None else numbers
    K = min(res.t.size, res0.t.size)
    t = res.t[:K]
    track = np.abs(res.y[:K][:, agents] - res0.y[:K][:, agents]).max(axis=2)  # y^d is the same in both runs
    cons = np.abs(res.z1[:K][:, agents] - res0.z1[:K][:, agents]).max(axis=2)
    shown = len(agents)
    cols = min(shown, 4)
    rows = -(-shown // cols)
    fig, axes = _figure(rows, cols, 1.75 * rows + 0.5)
    from matplotlib.ticker import NullFormatter

    finite = np.concatenate([track.ravel(), cons.ravel()])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    stats = []
    for i in range(shown):
        ax = axes[i // cols, i % cols]
        for data, style in ((track[:, i], {"color": "tab:red", "label": "tracking error"}),
                            (cons[:, i], {"color": "tab:blue", "ls": "--", "label": "consensus error"})):
            with np.errstate(divide="ignore", invalid="ignore"):
                tt, vv = envelope(t, data)
                ax.semilogy(tt, np.where(vv > 0, vv, np.nan), **style)
        stats.append({"agent": numbers[i] + 1, "tracking": float(np.nanmax(track[:, i])),
                      "consensus": float(np.nanmax(cons[:, i]))})
        if not np.any(track[:, i] > 0) and not np.any(cons[:, i] > 0):
            ax.text(0.5, 0.5, "identical", transform=ax.transAxes, ha="center")
        ax.set_title(f"agent {numbers[i] + 1}")
        ax.yaxis.set_minor_formatter(NullFormatter())
        if finite.size:  # fitted to the bulk of the data: a few early samples far below do not set the axis
            ax.set_ylim(0.5 * max(finite.min(), float(np.percentile(finite, 2))), 1.4 * finite.max())
        if i % cols:
            ax.set_yticklabels([])
        ax.set_xlabel("t (s)")
    for k in range(shown, rows * cols):
        axes[k // cols, k % cols].set_visible(False)
    axes[0, 0].set_ylabel("|with − without|")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=2, frameon=False)
    fig.subplots_adjust(left=0.08, right=0.99, top=1 - 0.5 / (1.75 * rows + 0.5), bottom=0.5 / (1.75 * rows + 0.5),
                        hspace=0.6, wspace=0.3)
    return _save(fig, path), stats


def report_figures(out_dir: Path, result, comparison=None, *, model: str | None = None,
                   bands: dict[str, float] | None = None, window: tuple[float, float] | None = None,
                   agents: list[int] | None = None, metrics=None, early=None,
                   only: tuple[str, ...] | None = None) -> dict[str, object]:
    """Draw the report's figures of one run (see the module docstring) into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        An existing folder.
    result : SimulationResult or FigureSamples
        The run with the observer, or the samples of it the figures draw
        (:func:`mascot.simulate.figure_samples.figure_samples` of ``agents`` and ``metrics``: what the report
        sends to its figure process).
    comparison : SimulationResult or FigureSamples, optional
        The same loop without the observer (adds ``observer.png``); as samples, of at least the agents of
        ``result``.
    model : str, optional
        For component names and units (:data:`MODEL_LABELS`).
    bands : dict, optional
        ``{"tracking": e, "consensus": e}``: claimed absolute bounds drawn in the final window.
    window : (float, float), optional
        The final window.
    agents : list of int, optional
        The agents drawn (0-based; :func:`mascot.simulate.agent_selection.select_agents`); default all (of
        FigureSamples: those it holds).
    metrics : Metrics, optional
        The run's metrics: with fewer ``agents`` than the run has, adds ``agents_summary.png``.
    early : SimulationResult or FigureSamples, optional
        The same run over its first EARLY_SAMPLES output steps, sampled at every integration
        step: the log-time axes draw the early transient from it (from LOG_START_STEPS steps); as samples,
        of at least the agents of ``result``.
    only : tuple of str, optional
        Draw only these of :data:`REPORT_FIGURES` (of those the arguments give); default all. A figure has
        the same bytes whichever call (and process) draws it: ``mascot report`` shares them out.

    Returns
    -------
    dict
        ``paths`` (list of Path, in print order) and ``observer`` (per agent the largest
        |with − without| of both errors; empty without ``comparison`` or when it is not drawn).
    """
    wanted = set(REPORT_FIGURES if only is None else only)
    if wanted - set(REPORT_FIGURES):
        raise ValueError(f"report_figures: unknown figures {sorted(wanted - set(REPORT_FIGURES))}; known: "
                         f"{', '.join(REPORT_FIGURES)}")
    import matplotlib

    from mascot.simulate.figure_samples import figure_samples, held_agents

    out_dir = Path(out_dir)
    names, yu, uu = MODEL_LABELS.get(model or "", ((), "", ""))
    N, every = held_agents(result)
    shown = every if agents is None else list(agents)
    # the drawn agents only (one streamed pass over each run), and the summary's bands from every agent
    samples = figure_samples(result, shown, metrics)
    held, run = samples.agents, samples.result
    m = run.y.shape[2]
    comp = [figure_text(names[j]) if j < len(names) else f"component {j + 1}" for j in range(m)]
    at = [samples.position(i) for i in shown]
    early = None if early is None else figure_samples(early, held).result
    paths: list[Path] = []
    stats: list[dict[str, float]] = []
    with matplotlib.rc_context(_RC):
        if "overview" in wanted:
            paths.append(_overview(out_dir / "overview.png", run, comp, yu, uu, at, early, shown))
        if "errors" in wanted:
            paths.append(_errors(out_dir / "errors.png", run, comp, yu, bands or {}, window, at, early, shown))
        if comparison is not None and "observer" in wanted:
            p, stats = _observer(out_dir / "observer.png", run, figure_samples(comparison, held).result, at, shown)
            paths.append(p)
        if len(shown) < N and metrics is not None and "agents_summary" in wanted:
            from .agent_summary_figure import draw_agent_summary

            paths.append(draw_agent_summary(out_dir / "agents_summary.png", samples, metrics, bands, width=PAGE_WIDTH,
                                            dpi=_DPI))
    return {"paths": paths, "observer": stats}
