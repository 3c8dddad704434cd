"""The controller C of a design: the CasADi functions, ``mascot_agent.h``/``.c`` and the example ``main.c``.

Per distinct controller c, ``mascot_ctrl<c>.c/.h`` holds the law (CasADi), its init
and its discrete update (:mod:`.discrete_update`); ``mascot_agent.h``/``mascot_agent.c``
(:mod:`.agent_library`) are the hand-readable face of them, ``main.c``
(:mod:`.example`) a program that runs them. The closed-loop simulator that a generated
project also holds is written by :mod:`mascot.simulate.compiled.project`.
"""

from __future__ import annotations

from . import naming
from .agent_library import agent_header, agent_source
from .discrete_update import RK4_STABILITY, internal_rate, update_accuracy, update_expressions
from .example import example_source
from .functions import FunctionRegistry, WorkSize
from .operating_points import operating_point, random_inputs
from .project_spec import CodegenSpec

__all__ = ["register_controllers", "update_info", "controller_texts"]


def register_controllers(spec: CodegenSpec) -> FunctionRegistry:
    """A registry holding, per distinct controller, its law, init and discrete update (one file each)."""
    reg = FunctionRegistry(spec.prefix)
    for cs in spec.controllers:
        file = naming.ctrl_file(cs.index)
        reg.register_function(file, cs.name, cs.controller.function)
        reg.register_function(file, cs.name + "_init", cs.controller.init)
        reg.register(file, cs.name + "_step", *update_expressions(cs.controller.function))
    return reg


def update_info(spec: CodegenSpec, step: float) -> dict[int, dict]:
    """Per controller: the internal dynamics' rate at the operating point, RK4's largest stable step, the step
    and the discrete update's accuracy on 64 random inputs (written into ``mascot_agent.h`` and the manifest)."""
    info = {}
    for cs in spec.controllers:
        f = cs.controller.function
        rate = internal_rate(f, operating_point(spec, cs))
        acc = update_accuracy(f, random_inputs(spec, cs, 64, seed=1), step)
        info[cs.index] = {"rate": rate, "h_max": RK4_STABILITY / rate if rate > 0 else None,
                          "h": step, "accuracy": acc}
    return info


def controller_texts(spec: CodegenSpec, design, sizes: dict[str, WorkSize], info: dict[int, dict], real: str,
                     versions: str) -> dict[str, str]:
    """The hand-written-style files of the controller: ``mascot_agent.h``, ``mascot_agent.c``, ``main.c``."""
    step = design.simulation.step
    return {
        naming.AGENT_HEADER: agent_header(spec, sizes, info, real, versions),
        naming.AGENT_SOURCE: agent_source(spec, versions, design.graph.adjacency, design.graph.pinning, real),
        naming.EXAMPLE_SOURCE: example_source(spec, design, step, real),
    }
