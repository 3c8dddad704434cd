"""Simulation of the closed loop: integration, trajectories, faults, metrics, the Lyapunov audit.

- :mod:`.backends`: the one dispatch of a run to its backend (python, c, through faults),
  the backends' names and methods and the ``"auto"`` rule.
- :mod:`.simulation`: the CasADi backend (fixed-step RK4, CVODES, BDF), chunked, with checks.
- :mod:`.compiled`: the compiled closed-loop simulator (the generated project, its build
  cache, ``mascot_sim``: RK4, Dormand-Prince, Rodas5P with a sparse LU), the c backend.
- :mod:`.integrators`: fixed-step RK4 as CasADi Functions (mapaccum chunks).
- :mod:`.output_grid`: the output sampling rule.
- :mod:`.run_size`: what a run keeps, estimated before it starts (the run limits).
- :mod:`.trajectory`: the result of a run and its ``.npz`` file.
- :mod:`.fault_run`: a design with ``[[faults]]`` run phase by phase.
- :mod:`.metrics`: final-window tracking and consensus errors, the simulation claims.
- :mod:`.lyapunov_audit`: V̇ ≤ −κV + M of (77) checked along a run.
- :mod:`.bounded_signals`: the signals the constants of M bound, and whether a run stays inside them.
- :mod:`.refute`: a state where V̇ + κV − M > 0, M taken at that state (``mascot refute``).
- :mod:`.refute_region`: states of Ω_p where a signal exceeds its enclosure (``mascot refute --region``).
- :mod:`.ipopt_search`: what refute's IPOPT searches share (Ctrl-C kept through a solve).
- :mod:`.control_systems`: the closed loop, a controller, a plant as python-control systems.
- :mod:`.system_functions`: the CasADi Functions behind them (names, initial states, params).
- :mod:`.linearize`: their linearisation by automatic differentiation (``control.StateSpace``).
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "BACKENDS": ".backends", "BACKEND_CHOICES": ".backends", "METHODS": ".backends", "Run": ".backends",
    "check_backend": ".backends", "resolve_backend": ".backends", "simulate_design": ".backends",
    "start_compiled": ".backends", "run_compiled_batch": ".backends",
    "simulate": ".simulation", "TOLERANCES": ".simulation",
    "SimulationResult": ".trajectory", "save_npz": ".trajectory", "load_npz": ".trajectory",
    "DEFAULT_OUTPUT_STEP": ".trajectory", "json_safe": ".trajectory", "FORMAT": ".trajectory",
    "VERSION": ".trajectory",
    "output_step_for": ".output_grid",
    "check_runs": ".run_size", "recorded_values": ".run_size",
    "phase_cuts": ".fault_run", "simulate_with_faults": ".fault_run", "phase_metrics": ".fault_run",
    "shifted_loop": ".fault_run",
    "Metrics": ".metrics", "compute_metrics": ".metrics", "claims_audit": ".metrics",
    "SIMULATION_CLAIMS": ".metrics", "FINAL_WINDOW": ".metrics",
    "BoundCheck": ".lyapunov_audit", "LyapunovAudit": ".lyapunov_audit", "audit": ".lyapunov_audit",
    "audit_values": ".lyapunov_audit", "violation_intervals": ".lyapunov_audit", "summary": ".lyapunov_audit",
    "run_audit": ".lyapunov_audit",
    "rk4_step": ".integrators", "rk4_chunk": ".integrators",
    "Signal": ".bounded_signals", "bounded_signals": ".bounded_signals", "BoundsAlongRun": ".bounded_signals",
    "check_bounds_along": ".bounded_signals",
    "RateRefutation": ".refute", "Refutation": ".refute", "refute": ".refute", "gap_function": ".refute",
    "EnclosureTest": ".refute_region", "RegionTest": ".refute_region", "refute_region": ".refute_region",
    "PARTS": ".system_functions", "SystemFunctions": ".system_functions", "system_functions": ".system_functions",
    "gain_parameters": ".system_functions", "scaled_design": ".system_functions", "to_control": ".control_systems",
    "initial_state": ".control_systems",
    "OperatingPoint": ".linearize", "operating_point": ".linearize", "linearize": ".linearize",
    "linearized_poles": ".linearize",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
