"""Numbers a paper states, compared with the numbers mascot computes.

A design's ``[claims]`` table holds values a paper prints. Each known claim name says
what it means and which command computes it. A value claim *agrees* when the computed
value, rounded to the number of decimals the claim was written with, equals the
claim (``4.4142`` is compared to 4 decimals); a bound claim ("within ±0.5 %")
agrees when the computed value is at most the claim; boolean claims when equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ClaimSpec", "KNOWN_CLAIMS", "Claim", "compare_claim", "decimals_of"]


@dataclass(frozen=True)
class ClaimSpec:
    """What a claim name means and which command computes it."""

    meaning: str
    computed_by: str  # "check" | "simulate"
    kind: str = "value"  # "value": equal at the claim's precision; "bound": computed <= claimed; "bool"


KNOWN_CLAIMS: dict[str, ClaimSpec] = {
    "lambda_max_delta": ClaimSpec("λmax(Δ) with Δ = 𝓛(L̃)⁻¹, Lemma 4 (28)", "check"),
    "C1_holds": ClaimSpec("λmin(Cᵢ¹) ≥ (kᵢ/2)·λmax(Δ) + (λ̄ᵢ¹ + 1)/2 holds for every agent", "check", "bool"),
    "kappa_positive": ClaimSpec("κ of (77) is positive for the design's constants", "check", "bool"),
    "tracking_error_percent": ClaimSpec(
        "final-window tracking error |yᵢ − yᵈ| within ± this % of the leader's amplitude", "simulate", "bound"),
    "consensus_error_percent": ClaimSpec(
        "final-window consensus error |zᵢ¹| within ± this % of the leader's amplitude", "simulate", "bound"),
    "network_only_error_percent": ClaimSpec(
        "final-window tracking error without the observer within ± this %", "simulate", "bound"),
}


@dataclass(frozen=True)
class Claim:
    """A claim beside its computed value."""

    name: str
    claimed: float
    computed: float
    agrees: bool
    meaning: str


def decimals_of(value: float) -> int:
    """Number of decimals in the shortest repr of ``value`` (``4.4142`` -> 4)."""
    text = repr(float(value))
    if "e" in text or "E" in text:
        mantissa, exp = text.lower().split("e")
        frac = mantissa.split(".")[1] if "." in mantissa else ""
        return max(0, len(frac.rstrip("0")) - int(exp))
    frac = text.split(".")[1] if "." in text else ""
    return len(frac.rstrip("0"))


def compare_claim(name: str, claimed: float | bool, computed: float | bool) -> Claim:
    """Compare a claim with its computed value at the claim's own precision."""
    spec = KNOWN_CLAIMS.get(name)
    meaning = spec.meaning if spec else name
    if spec is not None and spec.kind == "bound":
        return Claim(name, float(claimed), float(computed), bool(float(computed) <= float(claimed)), meaning)
    if isinstance(claimed, bool) or isinstance(computed, bool):
        c, v = float(bool(claimed)), float(bool(computed))
        return Claim(name, c, v, c == v, meaning)
    d = decimals_of(claimed)
    agrees = math.isclose(round(float(computed), d), float(claimed), rel_tol=1e-12, abs_tol=10.0 ** -(d + 6))
    return Claim(name, float(claimed), float(computed), bool(agrees), meaning)
