"""The paper's laws built with CasADi SX.

- :mod:`.hodo`: the high-order disturbance observer (9)-(14).
- :mod:`.rbf`: the Gaussian RBF network and the ⊙_m product (2)-(6).
- :mod:`.consensus`: consensus error (16) and surfaces (17)-(18).
- :mod:`.laws`: virtual controls (36), (45), (54), control (63), update laws, DSC filters (19).
- :mod:`.plant`: the true plant (1) with the design's uncertainty and disturbance.
- :mod:`.agent`: one CasADi Function per distinct agent controller.
- :mod:`.closed_loop`: the network-wide right-hand side over the graph (and faults).
- :mod:`.lyapunov`: the Lyapunov function (68) term by term and its derivative.
- :mod:`.bounded_signals`: the signals the constants of M (77) bound (B = −α̇, D^{(r)}, W*, ...).
- :mod:`.error_coordinates`: the coordinates ξ of V and the state as a function of them.
- :mod:`.threads`: the process-wide lock around CasADi work in threads (dask tasks).
"""

from mascot.kernel.lazy_exports import lazy_exports

_EXPORTS = {
    "hodo_estimates": ".hodo", "hodo_eta_dot": ".hodo", "observer_error_dynamics": ".hodo",
    "observer_matrix": ".hodo",
    "network_input": ".rbf", "rbf_basis": ".rbf", "stacked_basis": ".rbf", "odot_m": ".rbf", "phi_odot": ".rbf",
    "gamma_inv_blocks": ".rbf",
    "consensus_error": ".consensus", "leader_term": ".consensus", "surface": ".consensus",
    "VARIANTS": ".laws", "check_variant": ".laws", "zeta": ".laws", "nn_term": ".laws", "known_rate": ".laws",
    "alpha_1": ".laws", "alpha_2": ".laws", "alpha_q": ".laws", "control": ".laws",
    "control_first_order": ".laws", "weight_rate": ".laws", "filter_rate": ".laws",
    "plant_function": ".plant", "plant_parameters": ".plant", "disturbance_function": ".plant",
    "InternalLayout": ".agent", "AgentController": ".agent", "controller_function": ".agent",
    "AgentLayout": ".closed_loop", "ClosedLoop": ".closed_loop", "PhaseFaults": ".closed_loop",
    "noise_signal": ".closed_loop", "NOISE_TERMS": ".closed_loop", "build_closed_loop": ".closed_loop",
    "leader_function": ".closed_loop",
    "TERM_NAMES": ".lyapunov", "WeightFit": ".lyapunov", "LyapunovFunctions": ".lyapunov",
    "fit_optimal_weights": ".lyapunov", "lyapunov_terms": ".lyapunov", "true_disturbance": ".lyapunov",
    "Signal": ".bounded_signals", "bounded_signals": ".bounded_signals",
    "NotTriangular": ".error_coordinates", "ErrorCoordinates": ".error_coordinates",
    "error_coordinates": ".error_coordinates",
    "casadi_lock": ".threads",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
