"""Names fixed by rule: C identifiers, file names and the generator version.

Every C identifier mascot writes starts with ``mascot_``; the only part taken from the
design's text is the design name, passed through :func:`c_identifier` (characters
outside [A-Za-z0-9_] become ``_``, runs of ``_`` collapse, at most 32 characters).
File names never contain design text: they are the constants below.

For a design named ``jin2023-uav-attitude`` the prefix is
``mascot_jin2023_uav_attitude`` and, for distinct controller c (1-based, in order of
the first agent that uses it) and distinct plant p:

===============================  ===============================================
``<prefix>_ctrl<c>``             (x, xn[, yd], xi) -> (u, dxi), the controller
``<prefix>_ctrl<c>_init``        (x, xn[, yd]) -> (xi0), the initial internal state
``<prefix>_ctrl<c>_step``        (x, xn[, yd], xi, h) -> (u, xi_next), one update
``<prefix>_ctrl<c>_z1``          (x, xn[, yd]) -> (z1), its consensus error (16) (simulator only)
``<prefix>_plant<p>``            (t, x, u, p) -> (xdot), the plant (1) (simulator only)
``<prefix>_leader``              (t) -> (yd), the leader y^d(t) (simulator only)
``<prefix>_leader_dot``          (t) -> (ydot), its time derivative (simulator only)
``<prefix>_jac<k>``              (t, x, xi, xn, yd, ydot, p) -> (J, ft), agent kind k's
                                 block of the closed loop's Jacobian (simulator only)
===============================  ===============================================

Macros use the upper-case prefix (``MASCOT_JIN2023_UAV_ATTITUDE_CTRL1_NXI``).
"""

from __future__ import annotations

import re

__all__ = ["GENERATOR_VERSION", "c_identifier", "prefix", "ctrl_name", "consensus_name", "plant_name", "leader_name",
           "ctrl_file", "jac_name", "leader_dot_name", "MODEL_FILE", "AGENT_HEADER", "AGENT_SOURCE", "NETWORK_HEADER",
           "SIM_SOURCE",
           "EXAMPLE_SOURCE", "INPUTS_HEADER", "LIBRARY", "MANIFEST", "RAW_MAGIC", "INPUTS_MAGIC"]

#: Bumped whenever the generated C changes for the same design (part of every cache hash).
GENERATOR_VERSION = "mascot-codegen-11"

MODEL_FILE = "mascot_model"          # .c/.h: plants, leader, per-agent Jacobians (CasADi CodeGenerator)
AGENT_HEADER = "mascot_agent.h"      # the hand-readable header (codegen.agent_library)
AGENT_SOURCE = "mascot_agent.c"      # eval/init/update wrappers (codegen.agent_library)
NETWORK_HEADER = "mascot_network.h"  # graph (CSR) and layout (simulate.compiled.network_header)
INPUTS_HEADER = "mascot_inputs.h"    # default runtime inputs x(0), p (simulate.compiled.runtime_inputs)
SIM_SOURCE = "mascot_sim.c"          # the closed-loop simulator (simulate/compiled/templates/simulator.c)
EXAMPLE_SOURCE = "main.c"            # the example (codegen.example)
LIBRARY = "libmascot_agent.a"
MANIFEST = "mascot_codegen.json"
RAW_MAGIC = b"MASCOTTR"
INPUTS_MAGIC = b"MASCOTIN"

_MAX = 32


def c_identifier(text: str) -> str:
    """``text`` as the body of a C identifier: [A-Za-z0-9_] only, no ``__``, 1 to 32 characters.

    >>> c_identifier("jin2023-uav attitude/../x")
    'jin2023_uav_attitude_x'
    """
    out = re.sub(r"[^A-Za-z0-9_]+", "_", str(text))
    out = re.sub(r"_+", "_", out).strip("_")[:_MAX].rstrip("_")
    return out or "design"


def prefix(design_name: str) -> str:
    """``mascot_<c_identifier(design_name)>``, the prefix of every generated C name."""
    return "mascot_" + c_identifier(design_name)


def ctrl_name(pre: str, c: int) -> str:
    """The controller Function of distinct controller ``c`` (1-based)."""
    return f"{pre}_ctrl{int(c)}"


def consensus_name(pre: str, c: int) -> str:
    """The consensus error z^1 (16) of distinct controller ``c`` (the simulator's ``-s z1`` signal)."""
    return f"{ctrl_name(pre, c)}_z1"


def plant_name(pre: str, p: int) -> str:
    """The plant Function of distinct plant ``p`` (1-based)."""
    return f"{pre}_plant{int(p)}"


def leader_name(pre: str) -> str:
    """The leader Function."""
    return f"{pre}_leader"


def leader_dot_name(pre: str) -> str:
    """The leader's time derivative (the Rosenbrock method's f_t)."""
    return f"{pre}_leader_dot"


def jac_name(pre: str, k: int) -> str:
    """The Jacobian block Function of agent kind ``k`` (1-based; :func:`mascot.simulate.compiled.jacobian_blocks.jacobian_kinds`)."""
    return f"{pre}_jac{int(k)}"


def ctrl_file(c: int) -> str:
    """Stem of the CasADi-generated .c/.h of controller ``c``: ``mascot_ctrl<c>``."""
    return f"mascot_ctrl{int(c)}"
