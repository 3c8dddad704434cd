"""The paper's laws built with CasADi SX.

- :mod:`.expressions`: the whitelisting parser of design-file expressions.
- :mod:`.models`: agent models (1): F_i^q, G_i^q.
- :mod:`.hodo`: the high-order disturbance observer (9)-(14).
- :mod:`.rbf`: the Gaussian RBF network and the ⊙_m product (2)-(6).
- :mod:`.consensus`: consensus error (16) and surfaces (17)-(18).
- :mod:`.laws`: virtual controls (36), (45), (54), control (63), update laws, DSC filters (19).
- :mod:`.plant`: the true plant (1) with the design's uncertainty and disturbance.
- :mod:`.agent`: one CasADi Function per distinct agent controller.
- :mod:`.closed_loop`: the network-wide right-hand side over the graph (and faults).
- :mod:`.lyapunov`: the Lyapunov function (68) term by term and its derivative.
- :mod:`.integrators`: fixed-step RK4 as CasADi Functions (mapaccum chunks).
- :mod:`.threads`: the process-wide lock around CasADi work in threads (dask tasks).
"""
