"""One compiled simulator per structure of a sweep, built once and shipped to the workers.

A case's design differs from the sweep's base only in its varied keys. The keys that
the compiled simulator reads at run time (:mod:`mascot.simulate.compiled.runtime_inputs`: initial
states and plant-only parameters such as disturbance phases) do not change what is
compiled, so every case is served by the simulator of its *build design*: the base
with only the other (structural) varied keys applied (:func:`runtime_key` tells
which is which; :func:`mascot.sweep.cases.expand` records the build design's text
per case). A Monte Carlo over disturbance phases and initial attitudes therefore
compiles one simulator; a grid over a gain and a phase compiles one per gain value.

:func:`prepare_simulator` builds one (through the build cache,
:func:`mascot.simulate.compiled.build_cache.cached_build`) and returns its executable as bytes in a
:class:`SimBuild`, which dask hands to every case of that build, on whatever worker,
local or remote; :meth:`SimBuild.folder` writes it to a worker-local folder the first
time (or uses the cache's copy when it is the same machine's). Given the cases' runtime
keys it also holds their :class:`~.runtime_plan.RuntimePlan` (the build design's check
columns and where each runtime value goes), so that those cases need neither the loader
nor CasADi.
"""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .runtime_plan import RuntimePlan, plan_runtime

__all__ = ["SimBuild", "prepare_simulator", "runtime_key"]


@dataclass(frozen=True)
class SimBuild:
    """A compiled ``mascot_sim``: its cache folder's name, the executable's bytes and their sha256,
    and the runtime plan of its cases (None: they take the full path)."""

    name: str
    exe: bytes
    sha256: str
    plan: RuntimePlan | None = None

    def folder(self) -> Path:
        """A folder holding this ``mascot_sim`` on this machine (written on first use)."""
        from mascot.simulate.compiled.build_cache import cache_root

        cached = cache_root() / self.name / "mascot_sim"
        if cached.is_file() and _sha256(cached) == self.sha256:
            return cached.parent
        here = Path(tempfile.gettempdir()) / f"mascot-sweep-{os.getuid() if hasattr(os, 'getuid') else 0}" / \
            self.sha256[:24]
        exe = here / "mascot_sim"
        if not (exe.is_file() and _sha256(exe) == self.sha256):
            here.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".mascot_sim-", dir=here)
            with os.fdopen(fd, "wb") as f:
                f.write(self.exe)
            os.chmod(tmp, stat.S_IRWXU)
            os.replace(tmp, exe)
        return here


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def prepare_simulator(build_text: str, variant: str | None, runtime_keys: tuple[str, ...] = ()) -> SimBuild:
    """Compile (or take from the cache) the simulator of the design ``build_text``, with the observer.

    ``runtime_keys``: the varied keys of its cases that are runtime inputs; with any,
    the build carries their :func:`~.runtime_plan.plan_runtime` (None when it does not fit).
    Raises whatever the loader or the build raises (a case that needs it records it).
    Holds :data:`~mascot.symbolic.threads.casadi_lock` (it runs as a dask task).
    """
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.design.loader import loads_design
    from mascot.symbolic.threads import casadi_lock

    with casadi_lock:
        design = loads_design(build_text, source="sweep build design")
        folder = cached_build(design, variant=variant, observer=True, network=True)
        plan = plan_runtime(build_text, runtime_keys) if runtime_keys and not design.faults else None
    data = (folder / "mascot_sim").read_bytes()
    return SimBuild(folder.name, data, hashlib.sha256(data).hexdigest(), plan)


def runtime_key(parts: tuple[str | int, ...], base: dict, plant_only: set[str]) -> bool:
    """Whether the varied key ``parts`` (:func:`.cases.parse_key`) is a runtime input of the simulator.

    Runtime keys: an existing initial state (``agents[i].initial_state`` or an item of
    it, the same under ``agents_default``) and an existing parameter that only plants
    use (``system.parameters.NAME``, ``agents[i].parameters.NAME``,
    ``agents_default.parameters.NAME`` with NAME in ``plant_only``: for every agent of
    the base design a plant-only parameter or not one of its parameters). Anything
    else (gains, graph, faults, a new key) is structural.
    """
    node: object = base
    for p in parts:  # the whole path must exist in the base: a new key can change sizes
        if isinstance(p, int):
            if not isinstance(node, list) or p >= len(node):
                return False
        elif not isinstance(node, dict) or p not in node:
            return False
        node = node[p]  # type: ignore[index]
    head = parts[:2] if parts[:1] == ("agents",) else parts[:1]
    rest = parts[len(head):]
    if head[:1] not in (("agents",), ("agents_default",), ("system",)):
        return False
    if head[:1] != ("system",) and rest[:1] == ("initial_state",):
        return all(isinstance(p, int) for p in rest[1:])
    return len(rest) == 2 and rest[0] == "parameters" and isinstance(rest[1], str) and rest[1] in plant_only
