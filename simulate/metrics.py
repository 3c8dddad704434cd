"""Final-window metrics of a simulation and the audit of the paper's simulation claims.

Definitions (these are the ones the claims ``tracking_error_percent``,
``consensus_error_percent`` and ``network_only_error_percent`` use):

- the *final window* is the last 25 % of the simulated horizon,
  t >= t_end - 0.25 (t_end - t_0), t_end the last sample (of a diverged run: the last
  good sample);
- per agent i, the *final tracking error* is max over the window and over the m
  components of |y_i - y^d|, the *final consensus error* the same of |z_i^1| (16), and
  the *peak input* max over the whole run and the s components of |u_i|;
- *percent* means 100 times a value divided by the leader's amplitude
  A = max over the whole run and the m components of |y^d(t)|
  (Section IV: y^d has amplitude 1, so ±0.5 % is an error of 0.005). A = 0 gives NaN;
- a claim's computed value is the largest percent over the agents; a run that diverged
  counts as +inf (the claim disagrees, reported as null in JSON), an interrupted run
  decides nothing (its claims are skipped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .trajectory import SimulationResult, json_safe, sample_chunks
from mascot.design.claims import Claim, compare_claim

__all__ = ["Metrics", "compute_metrics", "final_errors", "percent_of_amplitude", "claims_audit", "SIMULATION_CLAIMS", "FINAL_WINDOW"]

#: Fraction of the horizon, at its end, over which the final errors are taken.
FINAL_WINDOW = 0.25
#: The claims a simulation decides, and which run each is computed on.
SIMULATION_CLAIMS = {
    "tracking_error_percent": "with observer",
    "consensus_error_percent": "with observer",
    "network_only_error_percent": "without observer",
}


@dataclass(frozen=True)
class Metrics:
    """Final-window errors and peak inputs of one run, per agent (index 0 is agent 1).

    Attributes
    ----------
    window : tuple of float
        (start, end) of the final window, s.
    amplitude : float
        A, the leader's amplitude (see the module docstring).
    tracking_error_final, consensus_error_final, peak_input : ndarray (N,)
    tracking_error_final_percent, consensus_error_final_percent : ndarray (N,)
        100 times the errors over A.
    diverged, interrupted : bool
        Copied from the run: the metrics then describe the samples before the stop.
    """

    window: tuple[float, float]
    amplitude: float
    tracking_error_final: np.ndarray
    consensus_error_final: np.ndarray
    peak_input: np.ndarray
    tracking_error_final_percent: np.ndarray
    consensus_error_final_percent: np.ndarray
    diverged: bool = False
    interrupted: bool = False

    @property
    def tracking_error_percent(self) -> float:
        """The largest final tracking error over the agents, % of A."""
        return float(np.max(self.tracking_error_final_percent))

    @property
    def consensus_error_percent(self) -> float:
        """The largest final consensus error over the agents, % of A."""
        return float(np.max(self.consensus_error_final_percent))

    def to_json(self) -> dict:
        """Plain JSON values (lists per agent; NaN as null)."""
        return json_safe({
            "window": list(self.window), "amplitude": self.amplitude,
            "tracking_error_final": self.tracking_error_final,
            "consensus_error_final": self.consensus_error_final,
            "peak_input": self.peak_input,
            "tracking_error_final_percent": self.tracking_error_final_percent,
            "consensus_error_final_percent": self.consensus_error_final_percent,
            "tracking_error_percent": self.tracking_error_percent,
            "consensus_error_percent": self.consensus_error_percent,
        })


def final_errors(t: np.ndarray, y: np.ndarray, yd: np.ndarray, z1: np.ndarray, window: float = FINAL_WINDOW
                 ) -> tuple[tuple[float, float], float, np.ndarray, np.ndarray]:
    """The final window, the amplitude A and per agent the final tracking and consensus errors.

    Parameters
    ----------
    t : ndarray (K,)
        Sample times (increasing).
    y, z1 : ndarray (K, N, m)
        Every y_i and z_i^1 of (16) at the samples.
    yd : ndarray (K, m)
        y^d at the samples.
    window : float
        Fraction of the horizon (module docstring).

    Returns
    -------
    window : (start, end)
    amplitude : float
    tracking, consensus : ndarray (N,)
        Not divided by A (see :func:`compute_metrics` for the percentages).
    """
    if not 0 < window <= 1:
        raise ValueError(f"window must be in (0, 1], found {window}")
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        raise ValueError("the result holds no samples")
    start = t[-1] - window * (t[-1] - t[0])
    sel = t >= start - 1e-12 * max(1.0, abs(t[-1]))
    N = y.shape[1]
    track, cons, A = np.full(N, -np.inf), np.full(N, -np.inf), -np.inf
    for part in sample_chunks(y, yd, z1):  # maxima, exact in any chunking; never a (K, N, m) temporary
        d = np.asarray(yd[part], dtype=float)
        A = np.maximum(A, np.abs(d).max())  # NaN propagates, as in one max over every sample
        inside = sel[part]
        if inside.any():
            err = np.abs(np.asarray(y[part], dtype=float)[inside] - d[inside, None, :])  # (k, N, m)
            track = np.maximum(track, err.max(axis=(0, 2)))
            cons = np.maximum(cons, np.abs(np.asarray(z1[part], dtype=float)[inside]).max(axis=(0, 2)))
    return (float(start), float(t[-1])), float(A), track, cons


def percent_of_amplitude(values: np.ndarray, A: float) -> np.ndarray:
    """``values`` as % of the leader's amplitude A (NaN when A = 0; module docstring)."""
    return values * (100.0 / A if A > 0 else np.nan)


def compute_metrics(result: SimulationResult, window: float = FINAL_WINDOW) -> Metrics:
    """The metrics of the module docstring for ``result`` (window: fraction of the horizon)."""
    span, A, track, cons = final_errors(result.t, result.y, result.yd, result.z1, window)
    u = result.u
    peak = np.full(u.shape[1], -np.inf)
    for part in sample_chunks(u):
        peak = np.maximum(peak, np.abs(np.asarray(u[part], dtype=float)).max(axis=(0, 2)))
    return Metrics(window=span, amplitude=A, tracking_error_final=track,
                   consensus_error_final=cons, peak_input=peak,
                   tracking_error_final_percent=percent_of_amplitude(track, A),
                   consensus_error_final_percent=percent_of_amplitude(cons, A), diverged=bool(result.diverged),
                   interrupted=bool(result.interrupted))


def claims_audit(metrics_with: Metrics | None, metrics_without: Metrics | None,
                 claims: dict[str, float]) -> list[Claim]:
    """Compare the design's simulation claims with the runs' metrics.

    ``tracking_error_percent`` and ``consensus_error_percent`` are computed on the run
    with the observer, ``network_only_error_percent`` (the tracking error) on the run
    without it. Claims absent from ``claims``, and claims whose run is ``None`` or was
    interrupted, are skipped; a diverged run computes +inf. Every claim here is a
    bound: it agrees when computed <= claimed.
    """
    def value(m: Metrics, v: float) -> float:
        return float("inf") if m.diverged else v

    computed = {}
    if metrics_with is not None and not metrics_with.interrupted:
        computed["tracking_error_percent"] = value(metrics_with, metrics_with.tracking_error_percent)
        computed["consensus_error_percent"] = value(metrics_with, metrics_with.consensus_error_percent)
    if metrics_without is not None and not metrics_without.interrupted:
        computed["network_only_error_percent"] = value(metrics_without, metrics_without.tracking_error_percent)
    return [compare_claim(name, claims[name], computed[name])
            for name in SIMULATION_CLAIMS if name in claims and name in computed]
