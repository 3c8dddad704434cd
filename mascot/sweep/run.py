"""Running the cases of a sweep: serially or on dask.distributed.

:func:`run_case` is the unit of work: it validates the case's design with the loader,
runs :func:`~mascot.verify.check.check_design` and, for ``what = "simulate"``, the
closed loop with the observer, and returns one row. It never raises: a case that is
invalid, fails or diverges is a row with ``error`` set, so one bad case never stops
the sweep.

:func:`run_sweep` sends the cases still to run to a ``LocalCluster`` (``workers``
processes, one thread each) or to an existing scheduler (``scheduler``), or runs them
in this process (``serial=True``). Rows are appended to a journal
(``<output>.cases.jsonl``) as the cases finish; a rerun with the same output skips
every case whose hash is in the journal. At the end the results table (Parquet or
CSV, by the output's extension) and the summary figure are written from the journal.
Dask retries a task whose worker was lost (``retries``).

With the C backend the compiled simulator is built once per build design
(:mod:`.builds`: one for a sweep that varies only initial states and plant-only
parameters), before the cases that need it, by one task whose result, the
executable, dask hands to every worker that runs those cases.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import DesignError
from .builds import SimBuild, prepare_simulator
from .cases import Case, base_document, expand
from .spec import SweepSpec, load_sweep

__all__ = ["run_case", "run_sweep", "results_table", "write_results", "summary_figure", "journal_path",
           "run_cases", "RESULT_COLUMNS", "OUTPUT_SUFFIXES"]

#: The columns of every row after the varied keys.
RESULT_COLUMNS = ("case", "feasible", "kappa", "binding", "tracking_error_percent", "consensus_error_percent",
                  "diverged", "backend", "wall_time", "error", "hash")
OUTPUT_SUFFIXES = (".parquet", ".csv")


def _backend(run: dict) -> str:
    from ..codegen.build import have_compiler

    if run["backend"] != "auto":
        return run["backend"]
    return "c" if have_compiler() else "python"


def _empty_row(case: Case) -> dict[str, Any]:
    return {"case": case.index, "feasible": None, "kappa": None, "binding": "", "tracking_error_percent": None,
            "consensus_error_percent": None, "diverged": None, "backend": "", "wall_time": 0.0, "error": "",
            "hash": case.hash}


def _error_text(exc: BaseException) -> str:
    text = str(exc) if isinstance(exc, DesignError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())


def run_case(case: Case, run: dict, build: SimBuild | None = None) -> dict[str, Any]:
    """Run one case; return its row (never raises for a problem of the case itself).

    ``build``: the compiled simulator of the case's build design (C backend); without
    it a C case takes (or makes) its own through the build cache.
    """
    start = time.perf_counter()
    row = _empty_row(case)
    try:
        from ..loader import loads_design
        from ..verify.check import check_design

        design = loads_design(case.text, source=f"case {case.index}")
        report = check_design(design)
        row["feasible"] = bool(report.feasible)
        row["kappa"] = None if report.kappa is None else float(report.kappa)
        b = report.binding
        if b is not None:
            row["binding"] = f"{b.term} (agent {b.agent}" + (f", q = {b.subsystem})" if b.subsystem else ")")
        if run["what"] == "simulate":
            row.update(_simulate(design, run, build))
    except Exception as exc:  # noqa: BLE001 - a case's failure is data, recorded in its row
        row["error"] = _error_text(exc)
    row["wall_time"] = time.perf_counter() - start
    return row


def run_cases(cases: list[Case], run: dict, build: SimBuild | None = None) -> list[dict[str, Any]]:
    """Run a batch of cases (one dask task) sharing one ``build``; see :func:`run_case`.

    The batch holds :data:`~mascot.symbolic.threads.casadi_lock`: tasks in threads of one
    worker process (``dask worker --nthreads 2``, ``LocalCluster(processes=False)``) run
    their CasADi work one at a time, since CasADi's symbolic core is not thread-safe.
    """
    from ..symbolic.threads import casadi_lock

    with casadi_lock:
        return [run_case(c, run, build) for c in cases]


def _simulate(design, run: dict, build: SimBuild | None = None) -> dict[str, Any]:
    from ..metrics import compute_metrics
    from ..simulate_cmd import output_step_for
    from ..symbolic.closed_loop import build_closed_loop

    T = run["t_final"] if run["t_final"] is not None else design.simulation.t_final
    h = run["step"] if run["step"] is not None else design.simulation.step
    backend = _backend(run)
    if design.faults:
        backend = "python"  # only the python backend simulates [[faults]]
    loop = build_closed_loop(design, run["variant"], observer=True, network=True)
    if backend == "c":
        from ..codegen.csim import simulate_c

        project = build.folder() if build is not None else None
        res = simulate_c(design, T, h, variant=run["variant"], output_step=output_step_for(T, h), loop=loop,
                         project=project)
    elif design.faults:
        from ..fault_run import simulate_with_faults

        _, res, _ = simulate_with_faults(design, run["variant"], observer=True, network=True, t_final=T, step=h,
                                         output_step=output_step_for(T, h), method="rk4")
    else:
        from ..simulation import simulate

        res = simulate(loop, T, h, output_step=output_step_for(T, h))
    out: dict[str, Any] = {"backend": backend, "diverged": bool(res.diverged)}
    if res.diverged:
        out["error"] = f"diverged: {res.message}" if res.message else "diverged"
    if len(res.t) >= 2:
        m = compute_metrics(res)
        out["tracking_error_percent"] = float(m.tracking_error_percent)
        out["consensus_error_percent"] = float(m.consensus_error_percent)
    return out


def _needs_build(run: dict) -> bool:
    return run["what"] == "simulate" and _backend(run) == "c"


def _by_build(cases: list[Case]) -> dict[str, list[Case]]:
    """The cases grouped by the text of their build design, in order of first appearance."""
    groups: dict[str, list[Case]] = {}
    for c in cases:
        groups.setdefault(c.build, []).append(c)
    return groups


def _run_serial(todo: list[Case], run: dict, record: Callable[[dict], None]) -> int:
    """Run ``todo`` in this process, one build per build design; return the number of builds."""
    if not _needs_build(run):
        for c in todo:
            record(run_cases([c], run)[0])
        return 0
    groups = _by_build(todo)
    for text, cases in groups.items():
        try:
            build = prepare_simulator(text, run["variant"])
        except Exception as exc:  # noqa: BLE001 - recorded in each of its cases
            for c in cases:
                record({**_empty_row(c), "error": _error_text(exc)})
            continue
        for c in cases:
            record(run_cases([c], run, build)[0])
    return len(groups)


def journal_path(output: Path) -> Path:
    """The journal of finished rows next to ``output``: ``results.parquet`` -> ``results.parquet.cases.jsonl``."""
    return output.with_name(output.name + ".cases.jsonl")


def _read_journal(path: Path) -> dict[str, dict]:
    rows: dict[str, dict] = {}
    if not path.is_file():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:  # a line cut by a crash: that case reruns
            continue
        if isinstance(row, dict) and isinstance(row.get("hash"), str):
            rows[row["hash"]] = row
    return rows


def _column_value(v: Any) -> Any:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def results_table(cases: list[Case], rows: dict[str, dict]) -> list[dict[str, Any]]:
    """The finished rows of ``cases`` in case order, the varied values first (numbers, else JSON text)."""
    keys = list(cases[0].values) if cases else []
    numeric = {k: all(isinstance(c.values[k], (int, float)) and not isinstance(c.values[k], bool) for c in cases)
               for k in keys}
    table = []
    for c in cases:
        row = rows.get(c.hash)
        if row is None:
            continue
        out = {k: (float(c.values[k]) if numeric[k] else json.dumps(c.values[k])) for k in keys}
        out.update({k: row.get(k) for k in RESULT_COLUMNS})
        out["case"] = c.index
        table.append(out)
    return table


def write_results(table: list[dict[str, Any]], output: Path) -> None:
    """Write the table as Parquet (``.parquet``) or CSV (``.csv``)."""
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.suffix == ".csv":
        import csv

        with output.open("w", newline="", encoding="utf-8") as f:
            if table:
                w = csv.DictWriter(f, fieldnames=list(table[0]))
                w.writeheader()
                w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in table)
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not table:
        pq.write_table(pa.table({}), output)
        return
    cols = {k: [r[k] for r in table] for k in table[0]}
    types = {"case": pa.int64(), "feasible": pa.bool_(), "diverged": pa.bool_(), "binding": pa.string(),
             "backend": pa.string(), "error": pa.string(), "hash": pa.string()}
    arrays = {}
    for k, v in cols.items():
        t = types.get(k)
        if t is None:
            t = pa.string() if any(isinstance(x, str) for x in v) else pa.float64()
        arrays[k] = pa.array(v, type=t)
    pq.write_table(pa.table(arrays), output)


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
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
        ax.set_title(f"{spec.name or 'sweep'}: κ and feasibility ({sum(bool(r['feasible']) for r in table)}"
                     f"/{len(table)} feasible)")
    elif spec.mode == "monte-carlo" and table:
        metrics = [m for m in ("kappa", "tracking_error_percent", "consensus_error_percent")
                   if any(r[m] is not None and math.isfinite(r[m]) for r in table)]
        if not metrics:
            return None
        fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False)
        for ax, m in zip(axes[0], metrics):
            vals = [r[m] for r in table if r[m] is not None and math.isfinite(r[m])]
            ax.hist(vals, bins=min(30, max(5, len(vals) // 5)), color="C0")
            ax.ticklabel_format(axis="x", style="plain", useOffset=False)
            ax.tick_params(axis="x", labelrotation=30)
            ax.set_xlabel(m)
            ax.set_ylabel("cases")
        diverged = sum(bool(r["diverged"]) for r in table)
        failed = sum(bool(r["error"]) for r in table)
        fig.suptitle(f"{spec.name or 'sweep'}: {len(table)} cases, {diverged} diverged, {failed} with an error")
    else:
        return None
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _output_path(output: str | Path | None, sweep_path: str | Path) -> Path:
    out = Path(output) if output is not None else Path(sweep_path).with_suffix(".results.parquet")
    if out.suffix not in OUTPUT_SUFFIXES:
        raise DesignError(f"unknown extension {out.suffix or '(none)'!r}, expected .parquet or .csv", key="-o")
    if out.is_dir():
        raise DesignError(f"{out} is a directory, expected a results file", key="-o")
    return out


def run_sweep(sweep_path: str | Path, output: str | Path | None = None, *, scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, processes: bool = True, retries: int = 2,
              batch: int | None = None,
              progress: Callable[[int, int], None] | None = None, spec: SweepSpec | None = None,
              cases: list[Case] | None = None) -> dict[str, Any]:
    """Run a sweep; return a summary (counts, output paths, cases per second).

    Parameters
    ----------
    sweep_path : path
        The sweep file (``base`` is relative to it).
    output : path, optional
        ``.parquet`` or ``.csv`` (default ``<sweep>.results.parquet``).
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:8786``); default a LocalCluster.
    workers : int, optional
        LocalCluster workers (default: the CPU count, at most 8).
    serial : bool
        Run in this process, without dask.
    processes : bool
        LocalCluster workers as processes (True) or threads of this process.
    retries : int
        Dask retries of a task whose worker was lost.
    batch : int, optional
        Cases per dask task (default: 1 for simulate, about 10 tasks per worker for check).
    progress : callable(done, total), optional
    """
    if workers is not None and workers < 1:
        raise DesignError(f"must be >= 1, found {workers}", key="--workers")
    if spec is None:
        spec = load_sweep(sweep_path)
    out = _output_path(output, sweep_path)
    if cases is None:
        base, _ = base_document(spec, sweep_path)
        cases = expand(spec, sweep_path, base)
    run = spec.run.model_dump()
    journal = journal_path(out)
    done = _read_journal(journal)
    todo = [c for c in cases if c.hash not in done]
    total, finished = len(cases), len(cases) - len(todo)
    skipped = finished
    if progress:
        progress(finished, total)
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with journal.open("a", encoding="utf-8") as jf:
        def record(row: dict) -> None:
            nonlocal finished
            done[row["hash"]] = row
            jf.write(json.dumps(row, allow_nan=True) + "\n")
            jf.flush()
            finished += 1
            if progress:
                progress(finished, total)

        if serial or not todo:
            builds = _run_serial(todo, run, record)
        else:
            builds = _run_dask(todo, run, record, scheduler=scheduler, workers=workers, processes=processes,
                               retries=retries, batch=batch)
    elapsed = time.perf_counter() - start
    table = results_table(cases, done)
    write_results(table, out)
    figure = summary_figure(spec, cases, table, out.with_suffix(".png"))
    return {"sweep": str(sweep_path), "mode": spec.mode, "what": spec.run.what, "cases": total, "ran": len(todo),
            "skipped": skipped, "feasible": sum(bool(r["feasible"]) for r in table),
            "diverged": sum(bool(r["diverged"]) for r in table), "failed": sum(bool(r["error"]) and not r["diverged"] for r in table),
            "simulators_built": builds,
            "elapsed": elapsed, "cases_per_second": (len(todo) / elapsed) if todo and elapsed > 0 else None,
            "output": str(out), "journal": str(journal), "figure": None if figure is None else str(figure),
            "cluster": "serial" if serial else (scheduler or f"LocalCluster({workers or _default_workers()})")}


def _default_workers() -> int:
    return max(1, min(8, os.cpu_count() or 1))


def _run_dask(todo: list[Case], run: dict, record: Callable[[dict], None], *, scheduler: str | None,
              workers: int | None, processes: bool, retries: int, batch: int | None = None) -> int:
    """Run ``todo`` on dask; return the number of simulator builds submitted."""
    import logging

    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        logging.getLogger("distributed").setLevel(logging.ERROR)
        cluster = LocalCluster(n_workers=workers or _default_workers(), threads_per_worker=1, processes=processes,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise DesignError(f"cannot connect to the dask scheduler {scheduler!r}: {exc}", key="--scheduler") \
                from None
    try:
        if batch is None:  # check cases take ~10 ms: batch them so task overhead does not dominate
            n = max(1, len(client.scheduler_info().get("workers", {})) or 1)
            batch = 1 if run["what"] == "simulate" else max(1, math.ceil(len(todo) / (n * 10)))
        groups = _by_build(todo) if _needs_build(run) else {"": todo}
        futures = {}
        for text, cases in groups.items():
            build = None
            if text:  # one build task; its result (the executable) goes to every worker that needs it
                build = client.submit(prepare_simulator, text, run["variant"], pure=False, retries=retries,
                                      key=f"mascot-build-{cases[0].hash[:16]}")
            for i in range(0, len(cases), batch):
                ch = cases[i:i + batch]
                fut = client.submit(run_cases, ch, run, build, key=f"mascot-cases-{ch[0].hash[:16]}-{ch[0].index}",
                                    pure=False, retries=retries)
                futures[fut] = ch
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - a failed build, or KilledWorker after the retries
                rows = [{**_empty_row(c), "error": _error_text(exc)} for c in futures[fut]]
            for row in rows:
                record(row)
        return sum(1 for text in groups if text)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
