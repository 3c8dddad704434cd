"""The design language: the TOML design file, its validation and resolution.

The errors, safe files, limits and lazy exports every layer uses are in :mod:`mascot.kernel`.

- :mod:`.schema`: the file's structure as pydantic models (unknown keys are errors).
- :mod:`.loader`: a file or text -> a resolved :class:`~.resolved.Design`
  (:func:`load_design`, :func:`loads_design`).
- :mod:`.resolver`: the resolution, every value checked against the dimensions; the
  per-agent ``[observer]``, ``[network]``, ``[analysis]`` in :mod:`.sections`.
- :mod:`.size_limits`: what a design may ask for (agents, order, dimensions, rules, states).
- :mod:`.resolved`: the resolved design as frozen dataclasses, per agent.
- :mod:`.values`: gains, numbers and per-subsystem tables, validated with key paths.
- :mod:`.expressions`: the whitelisting parser of design-file expressions into CasADi SX.
- :mod:`.agent_models`: the agent models (1): F_i^q, G_i^q, built in or from expressions.
- :mod:`.graphs`: adjacency from a matrix, an edge list or a generator; pinning.
- :mod:`.graph_structure`: the graph structure Lemma 4 needs (symmetric, pinned components).
- :mod:`.faults`: the ``[[faults]]`` schedule and the topologies it produces.
- :mod:`.claims`: the numbers a paper states, and how they are compared.
- :mod:`.writer`: edited designs written back with the source's comments (tomlkit).
- ``data/``: the embedded default design, the paper's Section IV example.
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "VARIANTS": ".resolved", "SystemSpec": ".resolved", "GraphSpec": ".resolved", "ObserverSpec": ".resolved",
    "NetworkSpec": ".resolved", "AnalysisSpec": ".resolved", "AgentSpec": ".resolved", "SimulationSpec": ".resolved",
    "Design": ".resolved",
    "load_design": ".loader", "loads_design": ".loader", "DEFAULT_DESIGN": ".loader", "MAX_FILE_BYTES": ".loader",
    "MAX_AGENTS": ".loader", "MAX_ORDER": ".loader", "MAX_DIM": ".loader", "MAX_OBSERVER_ORDER": ".loader",
    "MAX_RULES": ".loader", "MAX_STATE": ".loader", "MAX_STEPS": ".loader", "default_design_text": ".loader",
    "ClaimSpec": ".claims", "KNOWN_CLAIMS": ".claims", "Claim": ".claims", "compare_claim": ".claims",
    "decimals_of": ".claims",
    "ALLOWED_FUNCTIONS": ".expressions", "CONSTANTS": ".expressions", "MAX_LENGTH": ".expressions",
    "MAX_NODES": ".expressions", "MAX_DEPTH": ".expressions", "MAX_LITERAL": ".expressions",
    "MAX_EXPONENT": ".expressions", "check_name": ".expressions", "names_in": ".expressions",
    "parse_expression": ".expressions", "parse_vector": ".expressions", "parse_matrix": ".expressions",
    "AgentModelSX": ".agent_models", "BuiltinModel": ".agent_models", "BUILTIN_MODELS": ".agent_models", "build_model": ".agent_models",
    "model_expressions": ".agent_models", "state_symbols": ".agent_models", "expression_names": ".agent_models",
    "build_adjacency": ".graphs", "build_pinning": ".graphs", "GRAPH_KINDS": ".graphs",
    "graph_structure": ".graph_structure", "components": ".graph_structure", "validate_graph": ".graph_structure",
    "Fault": ".faults", "FAULT_KINDS": ".faults", "parse_faults": ".faults", "TopologyPhase": ".faults",
    "topology_phases": ".faults", "topology_at": ".faults",
    "Edit": ".writer", "source_document": ".writer", "apply_edits": ".writer", "dumps": ".writer",
    "diff": ".writer", "write_text": ".writer", "toml_gain": ".writer", "toml_value": ".writer",
    "per_q": ".writer",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
