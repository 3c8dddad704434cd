"""Where the tests find the checkout's files: the repository root, the test data, the examples."""

from __future__ import annotations

from pathlib import Path

#: The repository root (the checkout the tests run from).
ROOT = Path(__file__).resolve().parents[2]
#: tests/data: designs, bad inputs, reference files.
DATA = ROOT / "tests" / "data"
#: tests/data/designs: the small designs the tests run on.
DESIGNS = DATA / "designs"
#: examples/: the shipped example designs.
EXAMPLES = ROOT / "examples"
