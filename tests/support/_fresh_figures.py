"""Figures drawn by a script in fresh ``python`` processes, one per mode (no matplotlib cache is shared)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def draw_fresh(script: str, folder: Path, modes: tuple[str, ...]) -> dict[str, dict[str, bytes]]:
    """Run ``script`` (argv: an empty output folder, the mode) once per mode; per mode, every PNG below the
    folder (its path relative to it) and its bytes."""
    files = {}
    for mode in modes:
        out = folder / mode
        out.mkdir()
        subprocess.run([sys.executable, "-c", script, str(out), mode], check=True, capture_output=True, timeout=300)
        files[mode] = {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*.png"))}
    return files
