"""The resolved design: what a design file means, as numbers and strings per agent.

A design file is validated by :mod:`mascot.design.schema` (structure, types, key names) and
resolved by :mod:`mascot.design.loader` into the dataclasses below: every gain expanded to a
matrix of the right size, every per-agent override applied, every index counted from
1 as in the paper. Everything downstream (symbolic/, verify/, codegen/, reports/)
reads only these objects, never the raw TOML.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

__all__ = [
    "VARIANTS",
    "SystemSpec",
    "GraphSpec",
    "ObserverSpec",
    "NetworkSpec",
    "AnalysisSpec",
    "AgentSpec",
    "SimulationSpec",
    "Design",
    "agent_state_size",
]

#: The controller variants (docs/variants.md): the laws as printed, or with z¹ in place of z¹ + ϖ.
VARIANTS = ("as-printed", "tracking")


@dataclass(frozen=True)
class SystemSpec:
    """Dimensions and model of the agents (1).

    Attributes
    ----------
    agents : int
        N, the number of followers.
    order : int
        n, the number of subsystems (strict-feedback order).
    dim : int
        m, the dimension of each x^q.
    inputs : int
        s, the number of control inputs u_i.
    model : str
        A built-in model name or ``"expressions"``.
    parameters : dict of str to float
        Model parameters, usable by name in every expression.
    F : tuple of tuple of str
        For ``model = "expressions"``: F^q as m strings, q = 1..n. Empty otherwise.
    G : tuple of tuple of tuple of str
        For ``model = "expressions"``: G^q as an m x m (q = n: m x s) matrix of strings.
    """

    agents: int
    order: int
    dim: int
    inputs: int
    model: str
    parameters: dict[str, float]
    F: tuple[tuple[str, ...], ...] = ()
    G: tuple[tuple[tuple[str, ...], ...], ...] = ()


@dataclass(frozen=True)
class GraphSpec:
    """The communication graph and the leader's pinning weights.

    Attributes
    ----------
    adjacency : ndarray, shape (N, N)
        a_ij > 0 when agent i receives from agent j; non-negative, zero diagonal, symmetric
        unless ``directed``.
    pinning : ndarray, shape (N,)
        h_i >= 0, the weight of agent i's link to the virtual leader.
    directed : bool
        ``[graph] directed = true``: a_ij may differ from a_ji, and the leader must reach every
        agent along the links (a spanning tree rooted at the leader).
    """

    adjacency: np.ndarray
    pinning: np.ndarray
    directed: bool = False

    @property
    def symmetric(self) -> bool:
        """a_ij = a_ji exactly (always for an undirected graph)."""
        A = np.asarray(self.adjacency)
        return bool(np.array_equal(A, A.T))

    @property
    def one_way(self) -> bool:
        """Directed with some a_ij ≠ a_ji: Lemma 4 and the paper's V do not apply (docs/check.md §1b, §4f)."""
        return bool(self.directed and not self.symmetric)


@dataclass(frozen=True)
class ObserverSpec:
    """The high-order disturbance observer (9)-(12) of one agent.

    Attributes
    ----------
    order : int
        r, the observer order.
    subsystems : tuple of int
        The subsystems q (1-based) that carry an observer.
    gains : dict of int to tuple of ndarray
        q -> (k^{q1}, ..., k^{qr}), each m x m, the gains of (13).
    """

    order: int
    subsystems: tuple[int, ...]
    gains: dict[int, tuple[np.ndarray, ...]]


@dataclass(frozen=True)
class NetworkSpec:
    """The RBF network (2)-(6) of one agent.

    Attributes
    ----------
    subsystems : tuple of int
        The subsystems q (1-based) that carry a network.
    centers : ndarray, shape (iota,)
        Centres of the Gaussian rules along each input coordinate.
    width : float
        mu, the Gaussian width.
    learning_gain : dict of int to ndarray
        q -> Gamma_i^q, m x m, symmetric positive definite.
    leakage : dict of int to float
        q -> lambda_i^q > 0.
    """

    subsystems: tuple[int, ...]
    centers: np.ndarray
    width: float
    learning_gain: dict[int, np.ndarray]
    leakage: dict[int, float]

    @property
    def rules(self) -> int:
        """iota, the number of rules (basis functions) per output channel."""
        return int(self.centers.size)


@dataclass(frozen=True)
class AnalysisSpec:
    """The free constants of the proof of Theorem 1 for one agent.

    Attributes
    ----------
    Q : dict of int to ndarray
        q -> Q_i^q of (15), (m r) x (m r), symmetric positive definite; observer q only.
    a, b, pi : dict of int to float
        q -> a_i^q, b_i^q, pi_i^q > 0 of (76) and (74), q = 1..n.
    filter_weight : dict of int to float
        q -> ρ_B > 0 of the filter coupling ε^qᵀB^q ≤ (ρ_B/2)|ε^q|² + |B^q|²/(2ρ_B) (75),
        q = 1..n-1; the paper's (75) is ρ_B = 1 (docs/check.md §4e).
    filter_bound : dict of int to float or None
        q -> B-bar_i^q of (67) (a bound on ||B_i^q||), q = 1..n-1, when given.
    disturbance_bound : dict of int to float or None
        q -> beta_i^{qr}, a bound on ||D_i^{q(r)}||, observer q, when given.
    weight_bound : dict of int to float or None
        q -> a bound on ||W_i^{q*}||, network q, when given.
    leader_bound : float or None
        Y-bar >= sup_t |y^d(t)|, when given (needed for M where the leader term of
        docs/check.md section 4b is bounded into it).
    leader_rate_bound : float or None
        Y-bar_1 >= sup_t |dy^d/dt|, when given (needed for M of the ``tracking`` variant,
        docs/check.md section 4c).
    unobserved_bound : dict of int to float
        q -> a bound on ||D_i^q|| for a subsystem q without an observer whose compounded
        disturbance is not 0 (docs/check.md section 4d), when given.
    graph_weight : float or None
        p_i > 0 of a directed graph's weighted V (docs/check.md §4f), when given (every agent
        or none: the default is the closed form p = (L + H)⁻ᵀ1).
    """

    Q: dict[int, np.ndarray]
    a: dict[int, float]
    b: dict[int, float]
    pi: dict[int, float]
    filter_bound: dict[int, float] = field(default_factory=dict)
    disturbance_bound: dict[int, float] = field(default_factory=dict)
    weight_bound: dict[int, float] = field(default_factory=dict)
    leader_bound: float | None = None
    leader_rate_bound: float | None = None
    unobserved_bound: dict[int, float] = field(default_factory=dict)
    filter_weight: dict[int, float] = field(default_factory=dict)
    graph_weight: float | None = None


@dataclass(frozen=True)
class AgentSpec:
    """Everything about one follower, overrides applied.

    Attributes
    ----------
    index : int
        i, counted from 1.
    initial_state : ndarray, shape (n m,)
        x^1(0) then x^2(0) ... x^n(0).
    parameters : dict of str to float
        The model parameters for this agent (system parameters, overridden).
    uncertainty : dict of int to tuple of str
        q -> Delta f_i^q as m expressions (absent q: zero).
    disturbance : dict of int to tuple of str
        q -> d_i^q as m expressions (absent q: zero).
    k : float
        k_i > 0 of condition C1 and of kappa.
    C : tuple of ndarray
        C_i^1 .. C_i^n, each m x m, symmetric positive definite.
    Upsilon : tuple of ndarray
        Upsilon_i^1 .. Upsilon_i^{n-1}, the DSC filter time constants (19), m x m.
    g_bounds : tuple of float
        lambda-bar_i^1 .. lambda-bar_i^n >= lambda_max(G G^T) (Assumption 3); NaN where
        neither given nor computable (G not constant) and not needed.
    g_bounds_computed : tuple of bool
        Whether each bound was computed from a constant G (True) or given (False).
    variant : str
        The controller variant (``"as-printed"`` or ``"tracking"``).
    observer : ObserverSpec or None
    network : NetworkSpec or None
    analysis : AnalysisSpec
    """

    index: int
    initial_state: np.ndarray
    parameters: dict[str, float]
    uncertainty: dict[int, tuple[str, ...]]
    disturbance: dict[int, tuple[str, ...]]
    k: float
    C: tuple[np.ndarray, ...]
    Upsilon: tuple[np.ndarray, ...]
    g_bounds: tuple[float, ...]
    g_bounds_computed: tuple[bool, ...]
    variant: str
    observer: ObserverSpec | None
    network: NetworkSpec | None
    analysis: AnalysisSpec


@dataclass(frozen=True)
class SimulationSpec:
    """Horizon and step of the closed-loop simulation."""

    t_final: float
    step: float


def agent_state_size(agent: "AgentSpec", n: int, m: int) -> int:
    """The closed-loop states of one agent, as :mod:`mascot.symbolic.agent` lays them out.

    x (n m), the DSC filter states ᾱ of (19) ((n − 1) m), the HODO states η of (9)
    (r m per observed subsystem) and the weights Ŵ of (5) (ι m per networked subsystem).
    """
    size = n * m + (n - 1) * m
    if agent.observer:
        size += len(agent.observer.subsystems) * agent.observer.order * m
    if agent.network:
        size += len(agent.network.subsystems) * agent.network.rules * m
    return size


@dataclass(frozen=True)
class Design:
    """A validated, resolved design.

    Attributes
    ----------
    name : str
    source : str
        Where the design came from (a path, or ``"<embedded: jin2023_uav>"``).
    text_sha256 : str
        SHA-256 of the design file's bytes.
    system : SystemSpec
    graph : GraphSpec
    leader : tuple of str
        y^d(t) as m expressions in t.
    agents : tuple of AgentSpec
    simulation : SimulationSpec
    claims : dict of str to float
    faults : tuple of mascot.design.faults.Fault
        The scheduled faults (``[[faults]]``), validated.
    text : str
        The design file's text as it was loaded (``text_sha256`` is its hash).
    """

    name: str
    source: str
    text_sha256: str
    system: SystemSpec
    graph: GraphSpec
    leader: tuple[str, ...]
    agents: tuple[AgentSpec, ...]
    simulation: SimulationSpec
    claims: dict[str, float]
    faults: tuple = ()
    text: str = ""

    @property
    def has_observer(self) -> bool:
        """Whether any agent has a disturbance observer (else there is nothing to switch off)."""
        return any(a.observer is not None for a in self.agents)

    @property
    def has_network(self) -> bool:
        """Whether any agent has an RBF network."""
        return any(a.network is not None for a in self.agents)

    @property
    def state_size(self) -> int:
        """The size of the closed-loop state: :func:`agent_state_size` summed over the agents."""
        return sum(agent_state_size(a, self.system.order, self.system.dim) for a in self.agents)

    def as_run(self, variant: str | None = None, *, observer: bool = True, network: bool = True) -> "Design":
        """The design as a run uses it: every agent on ``variant`` (None or ``"per-agent"``: its own), without
        its observer unless ``observer``, without its networks unless ``network``.

        For the analysis of what is simulated (``mascot simulate --variant tracking --no-observer``
        is checked as a design whose agents run that): the text, hash and source stay the
        design file's, so the result is never a key of a build cache.
        """
        if (variant in (None, "per-agent") or all(a.variant == variant for a in self.agents)) and (
                observer or all(a.observer is None for a in self.agents)) and (
                network or all(a.network is None for a in self.agents)):
            return self
        agents = tuple(replace(a, variant=a.variant if variant in (None, "per-agent") else variant,
                               observer=a.observer if observer else None, network=a.network if network else None)
                       for a in self.agents)
        return replace(self, agents=agents)
