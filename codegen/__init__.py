"""C code generation from the CasADi controller, and the compiled closed-loop simulator.

One module per concept: :mod:`.naming` (names fixed by rule, sanitised), :mod:`.spec`
(what is generated: distinct controllers and plants, CSR graph, layout, cross-checked),
:mod:`.functions` (CasADi generation in one place: register, then generate),
:mod:`.update` (the discrete update), :mod:`.header` (``mascot_agent.h``/``.c``),
:mod:`.network_c` (``mascot_network.h``), :mod:`.example` (``main.c``), :mod:`.generate`
(a whole project and its manifest hash), :mod:`.build` (make, the build cache),
:mod:`.samples` (operating points, random inputs), :mod:`.csim` (the C simulation
backend), :mod:`.validate` (C against CasADi). C templates: ``templates/`` (simulator,
Dormand-Prince, Makefile, CMakeLists.txt).
See docs/codegen.md.
"""

from .build import BuildError, cache_root, cached_build, have_compiler, make
from .csim import read_raw, simulate_c
from .generate import Generated, generate_project, project_hash
from .spec import NetworkSpec, network_spec
from .validate import validate_controllers, validate_simulation

__all__ = ["BuildError", "cache_root", "cached_build", "have_compiler", "make", "read_raw", "simulate_c",
           "Generated", "generate_project", "project_hash", "NetworkSpec", "network_spec",
           "validate_controllers", "validate_simulation"]
