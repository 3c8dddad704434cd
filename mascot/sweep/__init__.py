"""Parameter sweeps and Monte Carlo campaigns over a design (``mascot sweep``; docs/sweep.md)."""

from .cases import Case, case_hash, expand, parse_key, set_key
from .run import run_case, run_sweep
from .spec import SweepSpec, load_sweep, loads_sweep

__all__ = ["Case", "SweepSpec", "case_hash", "expand", "load_sweep", "loads_sweep", "parse_key", "run_case",
           "run_sweep", "set_key"]
