"""Building the PDF stability report with Typst.

:func:`build_report` runs what the report needs (check; simulations unless asked not
to), draws the figures, writes ``data.json`` beside a copy of ``template.typ`` in a
temporary folder, compiles it with the ``typst`` package (compiler and fonts inside
the wheel, no network, system fonts ignored) and moves the PDF into place only when
everything succeeded, so a failure never leaves a partial PDF.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from mascot.design.resolved import Design
from mascot.kernel.errors import UsageError
from mascot.kernel.files import atomic_file, check_replaceable
from mascot.design.values import describe
from mascot.verify.check import check_design
from .context import report_context
from .figure_jobs import draw_here
from .graph_figure import draw_graph
from .schedule_figure import draw_schedule

__all__ = ["build_report", "report_date", "report_timestamp", "MAX_EPOCH"]


#: The latest ``SOURCE_DATE_EPOCH`` a date can be written for (9999-12-31 23:59:59 UTC).
MAX_EPOCH = 253_402_300_799


def report_timestamp() -> int:
    """Seconds since 1970 (UTC) of the report: ``SOURCE_DATE_EPOCH`` when set (reproducible builds), else now.

    Raises
    ------
    UsageError
        ``SOURCE_DATE_EPOCH`` is set but not a whole number of seconds 0 ... :data:`MAX_EPOCH`
        in ASCII digits (the reproducible-builds specification asks a build to fail on a
        malformed value rather than to ignore it).
    """
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not epoch:
        return int(_dt.datetime.now(_dt.timezone.utc).timestamp())
    if not (epoch.isascii() and epoch.isdigit()) or len(epoch) > 12 or int(epoch) > MAX_EPOCH:
        raise UsageError(f"expected seconds since 1970-01-01 UTC, 0 to {MAX_EPOCH}, in digits; found {describe(epoch)}",
                         option="SOURCE_DATE_EPOCH")
    return int(epoch)


def report_date(stamp: int | None = None) -> str:
    """The report's date (UTC) of ``stamp`` (default :func:`report_timestamp`: today, or ``SOURCE_DATE_EPOCH``)."""
    return _dt.datetime.fromtimestamp(report_timestamp() if stamp is None else stamp, _dt.timezone.utc).strftime(
        "%Y-%m-%d")


def build_report(
    design: Design,
    text: str,
    out: Path,
    *,
    force: bool = False,
    simulation: Callable[[Path], dict[str, Any]] | None = None,
    synthesis: Callable[[Path], dict[str, Any]] | None = None,
    codegen: Callable[[Path], dict[str, Any]] | None = None,
    sweeps: Sequence[Callable[[Path], dict[str, Any]]] = (),
    refute: Callable[[Path], dict[str, Any]] | None = None,
    report: Any = None,
    draw: Callable[..., Callable[[], Any]] | None = None,
) -> dict[str, Any]:
    """Write the stability report of ``design`` to ``out`` (PDF).

    Parameters
    ----------
    design : Design
    text : str
        The design file's text (its ASSUMPTION comments are listed in the report).
    out : Path
        The PDF to write. An existing file is an error unless ``force``.
    simulation, synthesis, codegen : callable, optional
        Each takes the figure folder and returns its section's data (see
        :mod:`.context`); None leaves the section out with a note saying so.
    sweeps : sequence of callable
        One per sweep of the Sweep section, each taking the figure folder and returning
        :func:`.sweep_section.sweep_section`'s data (empty: the section says none was given).
    report : CheckReport, optional
        ``check_design(design)`` when the caller has it (its region certificate can take seconds).
    draw : callable, optional
        ``draw(function, *args, **kwargs)`` takes the graph figure's job and returns a function that gives
        its result, asked for before the PDF is typeset (``mascot report``: its figure process's
        :meth:`~mascot.figure_process.FigureProcess.offer`, so that the graph is drawn there while this
        process simulates); default here, at once.

    Returns
    -------
    dict
        The report's data (what ``data.json`` held).
    """
    import typst

    out = check_replaceable(out, option="--output", force=force)
    stamp = report_timestamp()  # the PDF's CreationDate: now, or SOURCE_DATE_EPOCH when set (checked before the work)
    if not out.parent.exists():
        raise UsageError(f"folder {out.parent} does not exist", option="--output")
    report = check_design(design) if report is None else report
    with tempfile.TemporaryDirectory(prefix="mascot-report-") as tmp:
        work = Path(tmp)
        graph = (draw or draw_here)(draw_graph, design.graph.adjacency, design.graph.pinning, work / "graph.png")
        figures = {"graph": ""}  # its name once drawn (below)
        if report.switching is not None and report.switching.schedule:  # the mode sequence (docs/check.md §5b)
            horizon = max(design.simulation.t_final, *(e for _, e, _ in report.switching.schedule if e < float("inf")))
            figures["schedule"] = draw_schedule(report.switching, horizon, work / "schedule.png").name
        sim = simulation(work) if simulation else None
        syn = synthesis(work) if synthesis else None
        gen = codegen(work) if codegen else None
        swp = [section(work) for section in sweeps]
        ref = refute(work) if refute else None
        if ref:
            figures.update({f"refute{i}": f["file"] for i, f in enumerate(ref["figures"])})
        figures.update({s["figure"]: s["figure_file"] for s in swp if s.get("figure")})
        figures["graph"] = graph().name  # after the sections' own figures (they are taken from the last job back)
        if sim:
            figures.update({f["name"]: f["file"] for f in sim.get("figures", [])})
            if sim.get("lyapunov") and sim["lyapunov"].get("file"):
                figures["lyapunov"] = sim["lyapunov"]["file"]
        data = report_context(design, report, text=text, date=report_date(stamp), simulation=sim, synthesis=syn,
                              codegen=gen, figures=figures, sweeps=swp, refute=ref)
        (work / "data.json").write_text(json.dumps(data, indent=1, ensure_ascii=False), encoding="utf-8")
        template = resources.files("mascot.reports").joinpath("template.typ").read_text(encoding="utf-8")
        (work / "report.typ").write_text(template, encoding="utf-8")
        pdf = work / "report.pdf"
        typst.compile(str(work / "report.typ"), output=str(pdf), root=str(work), ignore_system_fonts=True,
                      timestamp=stamp)
        try:  # a new, unpredictable temporary file renamed over ``out``, never through a link
            with pdf.open("rb") as src, atomic_file(out, option="--output", replace=force) as dst:
                shutil.copyfileobj(src, dst)
        except OSError as exc:
            raise UsageError(f"cannot write {out}: {exc.strerror or exc}", option="--output") from None
    return data
