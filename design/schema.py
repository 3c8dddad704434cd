"""The design-file format, version 1, as pydantic models.

These models fix the *structure* of a design file: which tables and keys exist and
the type of each simple value. Unknown keys are errors (a typo must never be
ignored). Values whose shape depends on the dimensions (gains, expressions, initial
states) are typed loosely here and checked against N, n, m, s, r by
:mod:`mascot.design.loader`, which knows the dimensions. Every section that may be
overridden per agent (``controller``, ``observer``, ``network``, ``analysis``) has all
keys optional here; the loader reports a key that is missing after the overrides are
merged.

The key names are a contract: keys may be added, never renamed.
"""

from __future__ import annotations

import difflib
import typing
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from mascot.kernel.errors import DesignError
from .values import printable as _printable

__all__ = [
    "DesignModel",
    "SystemModel",
    "GraphModel",
    "LeaderModel",
    "ControllerModel",
    "ObserverModel",
    "NetworkModel",
    "CentersModel",
    "AnalysisModel",
    "BoundsModel",
    "AgentModel",
    "AgentDefaultsModel",
    "SimulationModel",
    "VARIANTS",
    "validate_document",
    "format_key",
]

from .resolved import VARIANTS

#: A finite number (TOML integers are accepted where floats are expected).
Number = Annotated[float, Field(allow_inf_nan=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class SystemModel(_Section):
    """``[system]``: dimensions and agent model (1)."""

    agents: Annotated[int, Field(ge=2)]
    order: Annotated[int, Field(ge=1)]
    dim: Annotated[int, Field(ge=1)]
    inputs: Annotated[int, Field(ge=1)] | None = None
    model: str
    parameters: dict[str, Number] = Field(default_factory=dict)
    F: dict[str, Any] | None = None
    G: dict[str, Any] | None = None


class _GraphKeys(_Section):
    """The keys that give an adjacency (a matrix, an edge list or a generator), shared by ``[graph]`` and ``[[topologies]]``."""

    adjacency: list[list[Number]] | None = None
    edges: list[list[Number]] | None = None
    kind: Literal["ring", "path", "star", "grid", "random-geometric"] | None = None
    neighbours: Annotated[int, Field(ge=1)] | None = None
    rows: Annotated[int, Field(ge=1)] | None = None
    cols: Annotated[int, Field(ge=1)] | None = None
    center: Annotated[int, Field(ge=1)] | None = None
    radius: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    seed: Annotated[int, Field(ge=0)] | None = None
    weight: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None


class GraphModel(_GraphKeys):
    """``[graph]``: adjacency a_ij (a matrix, an edge list or a generator), pinning h_i, ``directed``."""

    directed: bool | None = None
    pinning: list[Number] | dict[str, Number]


class TopologyModel(_GraphKeys):
    """``[[topologies]]``: another graph of a switching schedule (the keys of ``[graph]``; pinning defaults to its)."""

    pinning: list[Number] | dict[str, Number] | None = None


class RandomSwitchingModel(_Section):
    """``[switching] random``: exponential dwell times of mean ``mean_dwell``, the next graph uniform among the others."""

    mean_dwell: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    seed: Annotated[int, Field(ge=0)] = 0


class SwitchingModel(_Section):
    """``[switching]``: when the graphs of ``[[topologies]]`` are in force (times and sequence, or random)."""

    times: list[Number] | None = None
    sequence: list[int] | None = None
    random: RandomSwitchingModel | None = None


class LeaderModel(_Section):
    """``[leader]``: the virtual leader's output y^d(t), m expressions in t."""

    output: list[Any]


class ControllerModel(_Section):
    """``[controller]``: the gains of (36), (45), (54), (63) and the DSC filters (19)."""

    variant: Literal["as-printed", "tracking"] | None = None
    k: Number | None = None
    C: Any = None
    filter_time_constants: Any = None
    g_bounds: list[Number] | None = None


class ObserverModel(_Section):
    """``[observer]``: the HODO (9)-(12)."""

    order: Annotated[int, Field(ge=1)] | None = None
    subsystems: list[int] | None = None
    gains: list[list[Any]] | None = None


class CentersModel(_Section):
    """Evenly spaced RBF centres: ``count`` values from ``low`` to ``high``."""

    low: Number
    high: Number
    count: Annotated[int, Field(ge=1)]


class NetworkModel(_Section):
    """``[network]``: the RBF network (2)-(6) and its update law."""

    subsystems: list[int] | None = None
    centers: CentersModel | list[Number] | None = None
    width: Number | None = None
    learning_gain: Any = None
    leakage: Any = None


class BoundsModel(_Section):
    """``[analysis.bounds]``: bounds on the proof's unknown constants, for M."""

    filter: Any = None
    disturbance: Any = None
    weight: Any = None
    leader: Any = None
    leader_rate: Any = None
    unobserved: Any = None


class AnalysisModel(_Section):
    """``[analysis]``: the free constants of the proof (15), (74), (76)."""

    Q: Any = None
    a: Any = None
    b: Any = None
    pi: Any = None
    filter_weight: Any = None
    graph_weight: Any = None
    bounds: BoundsModel | None = None


class _AgentKeys(_Section):
    """The keys an ``[[agents]]`` entry and ``[agents_default]`` share."""

    uncertainty: dict[str, list[Any]] = Field(default_factory=dict)
    disturbance: dict[str, list[Any]] = Field(default_factory=dict)
    parameters: dict[str, Number] = Field(default_factory=dict)
    controller: ControllerModel | None = None
    observer: ObserverModel | None = None
    network: NetworkModel | None = None
    analysis: AnalysisModel | None = None


class AgentModel(_AgentKeys):
    """One ``[[agents]]`` entry."""

    index: Annotated[int, Field(ge=1)] | None = None
    initial_state: list[Number] | None = None


class AgentDefaultsModel(_AgentKeys):
    """``[agents_default]``: the keys of an ``[[agents]]`` entry applied to every agent.

    ``initial_state`` may also be N lists, one per agent.
    """

    initial_state: list[Number] | list[list[Number]] | None = None


class SimulationModel(_Section):
    """``[simulation]``: horizon and fixed step."""

    t_final: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 20.0
    step: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1e-4


def _printable_name(name: str) -> str:
    """A design's name is printed by every command: no control characters (ESC, CR, LF, ...)."""
    bad = next((i for i, c in enumerate(name) if not c.isprintable()), None)
    if bad is not None:
        raise ValueError(f"must be printable text; found the control character {repr(name[bad])[1:-1]} at "
                         f"position {bad + 1}")
    return name


class DesignModel(_Section):
    """A whole design file."""

    name: Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_printable_name)]
    format: Literal[1] = 1
    system: SystemModel
    graph: GraphModel
    leader: LeaderModel
    controller: ControllerModel
    observer: ObserverModel | None = None
    network: NetworkModel | None = None
    analysis: AnalysisModel | None = None
    claims: dict[str, Number | bool] = Field(default_factory=dict)
    agents: list[AgentModel] = Field(default_factory=list)
    agents_default: AgentDefaultsModel | None = None
    simulation: SimulationModel = Field(default_factory=SimulationModel)
    faults: list[dict[str, Any]] = Field(default_factory=list)  # checked by mascot.design.faults
    topologies: list[TopologyModel] = Field(default_factory=list)
    switching: SwitchingModel | None = None


def format_key(loc: typing.Sequence[Any]) -> str:
    """Format a location as a key path; list items are counted from 1.

    >>> format_key(("agents", 2, "initial_state"))
    'agents[3].initial_state'
    """
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part + 1}]"
        else:
            out += ("." if out else "") + _printable(str(part))
    return out



def _model_at(loc: typing.Sequence[Any]) -> type[BaseModel] | None:
    """The model class that holds the key at ``loc`` (for unknown-key messages)."""
    model: Any = DesignModel
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        model = _unwrap(field.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _unwrap(annotation: Any) -> Any:
    """Strip Optional/list/dict/Annotated down to a BaseModel subclass if there is one."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        inner = _unwrap(arg)
        if inner is not None:
            return inner
    return None


def _describe(value: Any) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"an integer of {len(str(abs(value))) if value.bit_length() < 14_000 else 'over 4000'} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


_TYPE_NAMES = {"model_type": "a table", "dict_type": "a table", "list_type": "a list", "float_type": "a number",
               "float_parsing": "a number", "int_type": "an integer", "int_from_float": "an integer",
               "int_parsing": "an integer", "bool_type": "a boolean", "string_type": "a string"}
"""How a type mismatch names what was expected."""

_BOUNDS = {"greater_than": ("gt", "greater than"), "greater_than_equal": ("ge", "greater than or equal to"),
           "less_than": ("lt", "less than"), "less_than_equal": ("le", "less than or equal to")}


def _message(err: dict[str, Any]) -> str:
    kind = err["type"]
    loc = err["loc"]
    ctx = err.get("ctx") or {}
    if kind == "float_type" and isinstance(err.get("input"), int) and not isinstance(err.get("input"), bool):
        return f"expected a finite number, found {_describe(err['input'])} (too large for a float)"
    if kind in _TYPE_NAMES and kind not in ("model_type", "dict_type"):
        return f"expected {_TYPE_NAMES[kind]}, found {_describe(err.get('input'))}"
    if kind in _BOUNDS and _BOUNDS[kind][0] in ctx:
        name, words = _BOUNDS[kind]
        bound = ctx[name]
        what = "an integer" if isinstance(bound, int) else "a number"
        return f"expected {what} {words} {bound:g}, found {_describe(err.get('input'))}"
    if kind == "string_too_short":
        return f"expected a non-empty string, found {_describe(err.get('input'))}"
    if kind == "string_too_long":
        return f"expected at most {ctx.get('max_length')} characters, found {len(str(err.get('input')))}"
    if kind == "extra_forbidden":
        name = _printable(str(loc[-1]))
        model = _model_at(_untagged(loc)[0])
        allowed = sorted(model.model_fields) if model else []
        hint = difflib.get_close_matches(name, allowed, n=1)
        msg = f"unknown key '{name}'"
        if hint:
            msg += f" (did you mean '{hint[0]}'?)"
        if allowed:
            msg += f"; allowed here: {', '.join(allowed)}"
        return msg
    if kind == "missing":
        return "missing required key"
    if kind == "finite_number":
        return f"expected a finite number, found {_describe(err.get('input'))}"
    text = err["msg"]
    if kind == "value_error":  # our own validators' messages say what was found
        return text.removeprefix("Value error, ")
    if text.startswith("Input should be"):
        text = "expected" + text[len("Input should be"):]
    if "input" in err and kind not in ("model_type", "dict_type"):
        text += f", found {_describe(err['input'])}"
    elif kind in ("model_type", "dict_type"):
        text = "expected a table, found " + _describe(err.get("input"))
    return text


def validate_document(document: dict[str, Any]) -> DesignModel:
    """Validate a parsed TOML document against format v1.

    Parameters
    ----------
    document : dict
        The output of :func:`tomllib.loads`.

    Returns
    -------
    DesignModel

    Raises
    ------
    DesignError
        For the first structural problem, naming its key path.
    """
    try:
        return DesignModel.model_validate(document)
    except ValidationError as exc:
        errors = _matching_branches(exc.errors())
        # Prefer the shallowest, most specific error.
        err = min(errors, key=lambda e: (len(_untagged(e["loc"])[0]), e["type"] != "extra_forbidden"))
        loc, _ = _untagged(err["loc"])
        message = _message(err)
        if _is_mismatch(err):  # every branch of a union refused the value's type
            site = err["loc"][:-1]
            wanted = [_TYPE_NAMES.get(e["type"], "?") for e in errors if _is_mismatch(e) and e["loc"][:-1] == site]
            message = f"expected {' or '.join(dict.fromkeys(wanted))}, found {_describe(err.get('input'))}"
        raise DesignError(message, key=format_key(loc) or None) from None


_UNION_TAGS = {"CentersModel", "list[float]", "float", "bool", "list[constrained-float]", "dict[str,float]",
               "list[list[float]]"}
"""The branch names pydantic puts in the location of an error inside a union."""


def _untagged(loc: typing.Sequence[Any]) -> tuple[tuple[Any, ...], int | None]:
    """``loc`` without its union branch name, and the position that name had (or None).

    A branch name follows ``centers`` (table or list) or a claim's name (number or boolean),
    so a user key that happens to read ``float`` is not mistaken for one."""
    for i, part in enumerate(loc):
        if isinstance(part, str) and part in _UNION_TAGS and i >= 1 and (
                loc[i - 1] in ("centers", "pinning", "initial_state") or (i >= 2 and loc[i - 2] == "claims")):
            return tuple(loc[:i]) + tuple(loc[i + 1:]), i
    return tuple(loc), None


def _is_mismatch(err: dict[str, Any]) -> bool:
    """Whether ``err`` says a union branch does not accept the value's type at all."""
    _, at = _untagged(err["loc"])
    return at is not None and at == len(err["loc"]) - 1 and err["type"] in _TYPE_NAMES


def _matching_branches(errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Drop a union branch's type mismatch when another branch accepted the type and failed
    deeper (a table of centres with a typo is reported as that typo, not as "not a list")."""
    deeper = {err["loc"][:_untagged(err["loc"])[1]] for err in errors
              if _untagged(err["loc"])[1] is not None and not _is_mismatch(err)}
    kept = [err for err in errors if not (_is_mismatch(err) and err["loc"][:-1] in deeper)]
    return kept or errors
