"""CasADi in threads: sweep tasks in threads of one process never abort it.

CasADi's symbolic core is not thread-safe (TECH-NOTES, December 2026): on main before
:data:`mascot.symbolic.threads.casadi_lock`, this sweep (2 dask workers x 2 threads in
one process) aborted the interpreter in about one run in three ("malloc(): unaligned
fastbin chunk detected", "Fatal Python error: Aborted" inside ``casadi.hessian``).
The sweep runs in a child process so that an abort is a failed assertion here, not a
dead test session. The rows are compared with a serial run of the same cases, an
independent execution path (no dask, one thread).
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest

SWEEP = """
name = "threads"
mode = "grid"
[[vary]]
key = "network.leakage"
grid = { low = 1.0, high = 40.0, count = 5 }
[[vary]]
key = "network.learning_gain"
values = [10.0, 20.0, 50.0, 100.0]
[run]
what = "check"
"""

CHILD = r"""
import json, logging, sys
from pathlib import Path
from dask.distributed import LocalCluster
from mascot.sweep import run_sweep

folder = Path(sys.argv[1])
sweep = folder / "s.toml"
rows = []
for rep in range(int(sys.argv[2])):
    with LocalCluster(n_workers=2, threads_per_worker=2, processes=False, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        summary = run_sweep(sweep, folder / f"threads{rep}.parquet", scheduler=cluster.scheduler_address,
                            batch=1)
    rows.append([summary["ran"], summary["failed"]])
print(json.dumps(rows))
"""


def _strip(path: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return [{k: v for k, v in r.items() if k != "wall_time"} for r in pq.read_table(path).to_pylist()]


@pytest.mark.subprocess
@pytest.mark.slow
def test_twenty_cases_on_threaded_workers_repeated_never_abort(tmp_path):
    from mascot.sweep import run_sweep

    (tmp_path / "s.toml").write_text(SWEEP)
    reps = 4
    r = subprocess.run([sys.executable, "-c", CHILD, str(tmp_path), str(reps)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f"the threaded sweep died (exit {r.returncode}): {r.stderr[-2000:]}"
    assert json.loads(r.stdout.strip().splitlines()[-1]) == [[20, 0]] * reps
    run_sweep(tmp_path / "s.toml", tmp_path / "serial.parquet", serial=True)
    serial = _strip(tmp_path / "serial.parquet")
    assert len(serial) == 20 and not any(row["error"] for row in serial)
    for rep in range(reps):
        assert _strip(tmp_path / f"threads{rep}.parquet") == serial


def test_the_lock_is_reentrant_and_excludes_other_threads():
    """Reentrant in one thread (a task calling code that locks again); exclusive across threads."""
    from mascot.symbolic.threads import casadi_lock

    seen = []
    with casadi_lock, casadi_lock:  # reentrant: a second acquire in the same thread does not block
        t = threading.Thread(target=lambda: seen.append(casadi_lock.acquire(timeout=0.05)))
        t.start()
        t.join()
    assert seen == [False]  # another thread could not take it while this one held it
    assert casadi_lock.acquire(blocking=False)  # released after the with-block
    casadi_lock.release()
