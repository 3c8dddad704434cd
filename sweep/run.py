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

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.limits import MAX_WORKERS_PER_CPU
from mascot.kernel.files import check_writable, refuse_link

from .builds import SimBuild, prepare_simulator
from .cases import Case, base_document, expand
from .figure import preload as preload_figure, summary_figure
from .journal import journal_path, open_journal, read_journal
from .results import OUTPUT_SUFFIXES, is_failed, results_table, write_results
from .rows import check_fields, empty_row, error_text, failed_row
from .sweep_file import SweepSpec, load_sweep

__all__ = ["run_case", "run_cases", "run_sweep", "failed_row"]



def _backend(run: dict) -> str:
    """The backend of the sweep's runs: ``[run] backend`` as :func:`_choose_backend` resolved it."""
    return run["backend"]


def _choose_backend(run: dict, todo: list[Case]) -> dict:
    """``run`` with ``"auto"`` resolved once for the sweep by the dispatcher's rule
    (:func:`mascot.simulate.backends.resolve_backend`), the work being every case to run on
    the first case's build design; ``backend_reason`` says why."""
    if run["what"] != "simulate" or not todo:
        return run
    from mascot.design.loader import loads_design
    from mascot.simulate.backends import resolve_backend, run_work

    design = None
    for case in todo:  # the first case whose build design loads; the others record their own errors
        try:
            design = loads_design(case.build, source="sweep build design")
            break
        except Exception:  # noqa: BLE001 - a case's failure is data, recorded in its row
            continue
    if design is None:
        return {**run, "backend": "python" if run["backend"] == "auto" else run["backend"],
                "backend_reason": "auto: no case's design loads" if run["backend"] == "auto" else ""}
    T = run["t_final"] if run["t_final"] is not None else design.simulation.t_final
    h = run["step"] if run["step"] is not None else design.simulation.step
    used, reason = resolve_backend(design, run["backend"], run.get("method", "rk4"),
                                   work=run_work(design, T, h, runs=len(todo)), option="run.backend")
    return {**run, "backend": used, "backend_reason": reason}


def run_case(case: Case, run: dict, build: SimBuild | None = None) -> dict[str, Any]:
    """Run one case; return its row (never raises for a problem of the case itself).

    ``build``: the compiled simulator of the case's build design (C backend); without
    it a C case takes (or makes) its own through the build cache. This is the full path:
    :func:`run_cases` takes the fast one for the cases it can.
    """
    start = time.perf_counter()
    row = empty_row(case)
    try:
        from mascot.design.loader import loads_design
        from mascot.verify.check import check_design

        design = loads_design(case.text, source=f"case {case.index}")
        row.update(check_fields(check_design(design)))
        if run["what"] == "simulate":
            row.update(_simulate(design, run, build))
    except Exception as exc:  # noqa: BLE001 - a case's failure is data, recorded in its row
        row["error"] = error_text(exc)
    row["wall_time"] = time.perf_counter() - start
    return row


def run_cases(cases: list[Case], run: dict, build: SimBuild | None = None) -> list[dict[str, Any]]:
    """Run a batch of cases (one dask task) sharing one ``build``; one row each, in order.

    With the build's runtime plan (:mod:`.runtime_plan`), the cases whose values are
    plain take the fast path (:func:`_fast_rows`: the build design's check columns, and
    all their compiled runs in one ``mascot_sim --batch`` process writing only y, y^d and
    z¹); every other case, and every fast run that did not finish cleanly, goes through
    :func:`run_case`.

    The batch holds :data:`~mascot.symbolic.threads.casadi_lock`: tasks in threads of one
    worker process (``dask worker --nthreads 2``, ``LocalCluster(processes=False)``) run
    their CasADi work one at a time, since CasADi's symbolic core is not thread-safe.
    """
    from mascot.symbolic.threads import casadi_lock

    fast: dict[int, dict[str, Any]] = {}
    if build is not None and build.plan is not None and run["what"] == "simulate":
        try:
            fast = _fast_rows(cases, run, build)
        except Exception:  # noqa: BLE001 - run_case gives each case its own row or error
            fast = {}
    with casadi_lock:
        return [fast[c.index] if c.index in fast else run_case(c, run, build) for c in cases]


#: What a fast run writes per sample (the metrics' signals, :func:`mascot.simulate.metrics.final_errors`).
FAST_SIGNALS = ("y", "yd", "z1")


def _fast_rows(cases: list[Case], run: dict, build: SimBuild) -> dict[int, dict[str, Any]]:
    """The rows (by case index) of the cases that the build's runtime plan serves and whose runs finish cleanly.

    The same grid, method, tolerances and state limit as :func:`_simulate`, one
    ``mascot_sim --batch`` process for all; the metrics by
    :func:`~mascot.simulate.metrics.final_errors`, as ``compute_metrics`` takes them. A
    row's ``wall_time`` is its share of the batch's time.
    """
    import tempfile

    import numpy as np

    from mascot.simulate.backends import run_compiled_batch
    from mascot.simulate.compiled.runtime_inputs import write_inputs
    from mascot.simulate.metrics import final_errors, percent_of_amplitude

    start = time.perf_counter()
    plan = build.plan
    T = run["t_final"] if run["t_final"] is not None else plan.t_final
    h = run["step"] if run["step"] is not None else plan.step
    N, m = plan.shape
    rows: dict[int, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="mascot-cases-") as tmp:
        inputs, which = [], []
        for c in cases:
            values = plan.inputs(c.values) if set(c.runtime_keys) == set(c.values) == set(plan.keys) else None
            if values is None:
                continue
            inputs.append(write_inputs(Path(tmp) / f"inputs{len(inputs)}.bin", values))
            which.append(c)
        if not inputs:
            return rows
        results, samples = run_compiled_batch(build.folder(), inputs, Path(tmp), t_final=T, step=h,
                                              method=run.get("method", "rk4"), signals=FAST_SIGNALS, shape=plan.shape)
        for c, (raw, code) in zip(which, results):
            if raw is None or code != 0 or raw.status != 0 or raw.t.size != samples + 1:
                continue
            K = raw.t.size
            _, A, track, cons = final_errors(raw.t, raw.y.reshape(K, N, m), raw.yd, raw.z1.reshape(K, N, m))
            rows[c.index] = {**empty_row(c), **plan.check, "backend": "c", "diverged": False,  # as Metrics' maxima
                             "tracking_error_percent": float(np.max(percent_of_amplitude(track, A))),
                             "consensus_error_percent": float(np.max(percent_of_amplitude(cons, A)))}
    share = (time.perf_counter() - start) / len(inputs)
    for row in rows.values():
        row["wall_time"] = share
    return rows


def _simulate(design, run: dict, build: SimBuild | None = None) -> dict[str, Any]:
    from mascot.simulate.backends import simulate_design
    from mascot.simulate.metrics import compute_metrics
    from mascot.simulate.output_grid import output_step_for

    T = run["t_final"] if run["t_final"] is not None else design.simulation.t_final
    h = run["step"] if run["step"] is not None else design.simulation.step
    backend = "python" if design.faults else _backend(run)  # only the python backend simulates [[faults]]
    c_options = {"project": build.folder() if build is not None else None} if backend == "c" else {}
    res = simulate_design(design, variant=run["variant"], observer=True, network=True, t_final=T, step=h,
                          output_step=output_step_for(T, h), backend=backend, method=run.get("method", "rk4"),
                          **c_options).result
    out: dict[str, Any] = {"backend": backend, "diverged": bool(res.diverged)}
    if res.diverged:
        out["error"] = f"diverged: {res.message}" if res.message else "diverged"
    if len(res.t) >= 2:
        m = compute_metrics(res)
        out["tracking_error_percent"] = float(m.tracking_error_percent)
        out["consensus_error_percent"] = float(m.consensus_error_percent)
    return out


def _check_method(run: dict) -> None:
    """Refuse, before any case runs, a C-only method that ``backend = "auto"`` would give to python."""
    from mascot.simulate.backends import METHODS

    if run["what"] == "simulate" and _backend(run) == "python" and run.get("method", "rk4") not in METHODS["python"]:
        raise DesignError(f"{run['method']} runs on the c backend only, and no C compiler (cc, gcc, clang or $CC) and "
                          "make were found", key="run.method")


def _needs_build(run: dict) -> bool:
    return run["what"] == "simulate" and _backend(run) == "c"


#: Cases per :func:`run_cases` call in a serial run (one ``mascot_sim --batch`` process each).
SERIAL_BATCH = 10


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
            record(run_case(c, run))
        return 0
    groups = _by_build(todo)
    for text, cases in groups.items():
        try:
            build = prepare_simulator(text, run["variant"], cases[0].runtime_keys)
        except Exception as exc:  # noqa: BLE001 - recorded in each of its cases
            for c in cases:
                record(failed_row(c, exc))
            continue
        for i in range(0, len(cases), SERIAL_BATCH):
            for row in run_cases(cases[i:i + SERIAL_BATCH], run, build):
                record(row)
    return len(groups)


def _output_path(output: str | Path | None, sweep_path: str | Path) -> Path:
    out = Path(output) if output is not None else Path(sweep_path).with_suffix(".results.parquet")
    if out.suffix not in OUTPUT_SUFFIXES:
        raise UsageError(f"unknown extension {out.suffix or '(none)'!r}, expected .parquet or .csv", option="-o")
    if os.path.isdir(out):
        raise UsageError(f"{out} is a directory, expected a results file", option="-o")
    return out


def _check_output(out: Path, journal: Path, force: bool) -> bool:
    """Refuse links, and an existing ``out`` that is not this sweep's (no journal beside it) unless ``force``.

    Returns whether the results table may replace a file at ``out`` when it is written:
    with ``force``, or when ``out`` is there now (this sweep's own results, a rerun). A
    file that appears at ``out`` only later (another run's) is never replaced without ``force``.
    """
    refuse_link(out, option="-o")
    refuse_link(journal, option="-o")
    there = os.path.lexists(out)
    if there and not force and not os.path.lexists(journal):
        raise UsageError(f"{out} exists and is not the results of a sweep (no {journal.name} beside it); "
                         "use --force to replace it", option="-o")
    return force or there


def run_sweep(sweep_path: str | Path, output: str | Path | None = None, *, scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, processes: bool = True, retries: int = 2,
              batch: int | None = None,
              progress: Callable[[int, int], None] | None = None, spec: SweepSpec | None = None,
              cases: list[Case] | None = None, force: bool = False) -> dict[str, Any]:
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
        Cases per dask task (default: about 10 tasks per worker).
    progress : callable(done, total), optional
    force : bool
        Replace an existing ``output`` that is not this sweep's (no journal
        ``<output>.cases.jsonl`` beside it); one with its journal is resumed without it.
    """
    if workers is not None and not 1 <= workers <= _max_workers():
        raise UsageError(f"must be between 1 and {_max_workers()} ({MAX_WORKERS_PER_CPU} worker processes per CPU "
                         f"of this machine), found {workers}", option="--workers")
    if spec is None:
        spec = load_sweep(sweep_path)
    out = _output_path(output, sweep_path)
    journal = journal_path(out)
    replace = _check_output(out, journal, force)
    check_writable(out, option="-o")  # before the cases, not after them
    if cases is None:
        base, _ = base_document(spec, sweep_path)
        cases = expand(spec, sweep_path, base)
    done = read_journal(journal)
    todo = [c for c in cases if c.hash not in done]
    run = _choose_backend(spec.run.model_dump(), todo)
    _check_method(run)
    total, finished = len(cases), len(cases) - len(todo)
    skipped = finished
    if progress:
        progress(finished, total)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure_libs = preload_figure() if todo else None  # imported while the cases run
    start = time.perf_counter()
    with open_journal(journal) as jf:  # a torn last line is ended first; never through a link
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
    write_results(table, out, replace=replace)
    if figure_libs is not None:
        figure_libs.join()
    figure = summary_figure(spec, cases, table, out.with_suffix(".png"))
    return {"sweep": str(sweep_path), "mode": spec.mode, "what": spec.run.what, "cases": total, "ran": len(todo),
            "skipped": skipped, "certified": sum(r.get("verdict") == "certified" for r in table),
            "feasible": sum(bool(r["feasible"]) for r in table),
            "diverged": sum(bool(r["diverged"]) for r in table), "failed": sum(is_failed(r) for r in table),
            "simulators_built": builds,
            "elapsed": elapsed, "cases_per_second": (len(todo) / elapsed) if todo and elapsed > 0 else None,
            "output": str(out), "journal": str(journal), "figure": None if figure is None else str(figure),
            "cluster": "serial" if serial else (scheduler or f"LocalCluster({workers or _default_workers()})")}


def _max_workers() -> int:
    """The most LocalCluster workers this machine runs: :data:`~mascot.kernel.limits.MAX_WORKERS_PER_CPU` per CPU."""
    return MAX_WORKERS_PER_CPU * max(1, os.cpu_count() or 1)


def _default_workers() -> int:
    return max(1, min(8, os.cpu_count() or 1))


def _run_dask(todo: list[Case], run: dict, record: Callable[[dict], None], *, scheduler: str | None,
              workers: int | None, processes: bool, retries: int, batch: int | None = None) -> int:
    """Run ``todo`` on dask; return the number of simulator builds submitted.

    On a LocalCluster (this machine) a sweep with one build design builds its simulator in
    a thread of this process while the cluster starts, and scatters it to the workers;
    otherwise (several build designs, or a remote scheduler) each is one task, on a worker
    (in parallel; on a remote scheduler, the workers' platform's executable).
    """
    import logging
    from concurrent.futures import ThreadPoolExecutor

    from dask.distributed import Client, LocalCluster, as_completed

    groups = _by_build(todo) if _needs_build(run) else {"": todo}
    cluster, pool, local = None, None, {}
    # one build (a Monte Carlo over runtime inputs): made here while the cluster starts (it holds casadi_lock:
    # safe beside the cluster's threads); several: one task each, so that the workers compile them in parallel
    if scheduler is None and sum(1 for text in groups if text) == 1:
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mascot-build")
        local = {text: pool.submit(prepare_simulator, text, run["variant"], cases[0].runtime_keys)
                 for text, cases in groups.items() if text}
    if scheduler is None:
        logging.getLogger("distributed").setLevel(logging.ERROR)
        cluster = LocalCluster(n_workers=workers or _default_workers(), threads_per_worker=1, processes=processes,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise UsageError(f"cannot connect to the dask scheduler {scheduler!r}: {exc}", option="--scheduler") \
                from None
    try:
        if batch is None:  # a case takes 10-20 ms (check, fast simulate): batches keep dask's ~2 ms a task small
            n = max(1, len(client.scheduler_info().get("workers", {})) or 1)
            batch = max(1, math.ceil(len(todo) / (n * 10)))
        futures = {}
        for text, cases in groups.items():
            build = None
            if text in local:  # built here: scattered once, to every worker that needs it
                try:
                    build = client.scatter(local[text].result(), hash=False)
                except Exception as exc:  # noqa: BLE001 - recorded in each of its cases
                    for c in cases:
                        record(failed_row(c, exc))
                    continue
            elif text:  # one build task; its result (the executable) goes to every worker that needs it
                build = client.submit(prepare_simulator, text, run["variant"], cases[0].runtime_keys, pure=False,
                                      retries=retries, key=f"mascot-build-{cases[0].hash[:16]}")
            for i in range(0, len(cases), batch):
                ch = cases[i:i + batch]
                fut = client.submit(run_cases, ch, run, build, key=f"mascot-cases-{ch[0].hash[:16]}-{ch[0].index}",
                                    pure=False, retries=retries)
                futures[fut] = ch
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - a failed build, or KilledWorker after the retries
                rows = [failed_row(c, exc) for c in futures[fut]]
            for row in rows:
                record(row)
        return sum(1 for text in groups if text)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
