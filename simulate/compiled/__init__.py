"""The compiled closed-loop simulator: the generated project, its build cache, ``mascot_sim`` and its files.

- :mod:`.project`: a generated project: the controller C (:mod:`mascot.codegen`) and the
  simulator beside it (``mascot_model``, ``mascot_network.h``, ``mascot_inputs.h``,
  ``mascot_sim.c``, the integrators), build files and the manifest.
- :mod:`.jacobian_blocks`: the closed loop's per-agent Jacobian blocks (the Rosenbrock method's J).
- :mod:`.network_header`: ``mascot_network.h``, the tables the simulator runs on.
- :mod:`.runtime_inputs`: initial states and plant-only parameters given at run time (``-i``).
- :mod:`.build_cache`: one built project per structure (``~/.cache/mascot``).
- :mod:`.raw_trajectory`: the file ``mascot_sim`` writes, and its reader.
- :mod:`.simulator_process`: running ``mascot_sim`` (one run, or many in one ``--batch`` process).
- :mod:`.backend`: the ``"c"`` simulation backend (:func:`~.backend.simulate_c`), as the
  dispatcher :mod:`mascot.simulate.backends` runs it.

The C templates are in ``templates/``: ``simulator.c`` (the run loop and its file
output), ``dormand_prince.h``, the Rosenbrock method in ``rosenbrock_tableaux.h``,
``sparse_lu.h`` (the Jacobian's pattern, minimum-degree ordering, symbolic and numeric
LU), ``rosenbrock_step.h`` and ``rosenbrock_run.h`` (joined into the project's
``mascot_ros.h``), ``Makefile.in`` and ``CMakeLists.txt.in``. See docs/codegen.md.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "Generated": ".project", "generate_project": ".project", "project_hash": ".project",
    "structure_hash": ".project", "RUNTIME_FILES": ".project", "SIMULATOR_TEMPLATES": ".project",
    "cache_root": ".build_cache", "build_hash": ".build_cache", "cached_build": ".build_cache",
    "RuntimeInputs": ".runtime_inputs", "runtime_inputs": ".runtime_inputs", "write_inputs": ".runtime_inputs",
    "read_inputs": ".runtime_inputs", "inputs_header": ".runtime_inputs",
    "RawRun": ".raw_trajectory", "read_raw": ".raw_trajectory", "SIGNALS": ".raw_trajectory",
    "DEFAULT_SIGNALS": ".raw_trajectory", "STATUS": ".raw_trajectory",
    "ROSENBROCK": ".simulator_process", "run_simulator": ".simulator_process", "SimulatorProcess": ".simulator_process",
    "BatchRun": ".simulator_process", "run_batch": ".simulator_process",
    "METHODS": ".backend", "ADAPTIVE": ".backend", "adaptive_options": ".backend", "SIGNALS_ONLY": ".backend",
    "StartedRun": ".backend", "start_c": ".backend", "simulate_c": ".backend",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
