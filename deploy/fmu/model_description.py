"""``modelDescription.xml`` of an FMI 2.0 co-simulation FMU, from a list of variables.

:func:`model_description` writes the elements in the order of the FMI 2.0 schema
(``fmiModelDescription``: ``CoSimulation`` with its ``SourceFiles``, ``UnitDefinitions``,
``TypeDefinitions``, ``LogCategories``, ``DefaultExperiment``, ``ModelVariables``,
``ModelStructure`` with ``Outputs`` and ``InitialUnknowns``), with
``variableNamingConvention="structured"``. Each :class:`Variable` carries its value
reference, causality, variability, initial, start value, unit and description; the
structure's indices (1-based positions in ``ModelVariables``) and the outputs'
dependencies are derived here from the variables' names, so the XML and the C value
references (:mod:`.interface`) come from one list.

The text is deterministic: attribute order as written, reals as ``repr`` (shortest
round-trip), no date (``generationDateAndTime`` is optional and left out, so the same
generated code gives the same bytes). Reference: Modelica Association, *Functional
Mock-up Interface for Model Exchange and Co-Simulation*, version 2.0.x, sections 2.2
(the model description) and 4.3 (co-simulation).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Variable", "Unit", "Enumeration", "model_description", "LOG_CATEGORIES", "real_text"]

#: Log categories the FMUs use (errors and warnings are always logged; logAll: debug messages).
LOG_CATEGORIES = (("logStatusError", "errors: invalid calls, invalid values, evaluation errors, divergence"),
                  ("logStatusWarning", "warnings (a communication step above the update's stability limit)"),
                  ("logAll", "debug messages (with fmi2SetDebugLogging)"))


@dataclass(frozen=True)
class Unit:
    """One unit: its ``name`` and SI base-unit exponents (``kg``, ``m``, ``s``, ``rad``, ...)."""

    name: str
    exponents: tuple[tuple[str, int], ...]


@dataclass(frozen=True)
class Enumeration:
    """An enumeration type: ``name`` and ``items`` (name, value, description)."""

    name: str
    items: tuple[tuple[str, int, str], ...]


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable.

    Attributes
    ----------
    name : str
        Structured name (``y[1,2]``, ``agent[2].phase``).
    vr : int
        Value reference, unique per base type (Real; Integer for enumerations).
    causality, variability : str
        FMI 2.0 causality (``parameter``, ``input``, ``output``, ``local``) and variability.
    description : str
    kind : str
        ``Real`` or ``Enumeration`` (whose ``declared_type`` names an :class:`Enumeration`).
    initial : str or None
        ``exact``, ``calculated`` or None (the standard's default for the combination).
    start : float or int or None
    unit : str or None
    declared_type : str or None
    depends : tuple of str or None
        Outputs only: the names of the inputs it depends on (empty: none; None: all).
    """

    name: str
    vr: int
    causality: str
    variability: str
    description: str
    kind: str = "Real"
    initial: str | None = None
    start: float | int | None = None
    unit: str | None = None
    declared_type: str | None = None
    depends: tuple[str, ...] | None = None


def real_text(v: float) -> str:
    """``v`` as an xs:double attribute (shortest round-trip form); refuses inf and NaN.

    >>> real_text(1e-4), real_text(20.0), real_text(-3)
    ('0.0001', '20.0', '-3.0')
    """
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"fmu: a start value must be finite, found {v}")
    return repr(v)


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:
    return ET.SubElement(parent, tag, {k: v for k, v in attrs.items() if v is not None})


def model_description(*, model_name: str, identifier: str, guid: str, description: str, generation_tool: str,
                      version: str, variables: Sequence[Variable], source_files: Sequence[str],
                      experiment: dict[str, float], units: Sequence[Unit] = (),
                      enumerations: Sequence[Enumeration] = ()) -> str:
    """The text of ``modelDescription.xml`` (UTF-8, with the XML declaration).

    Parameters
    ----------
    model_name, identifier, guid, description, generation_tool, version : str
        ``identifier`` is the ``modelIdentifier`` (a C identifier: the shared library's
        name); ``guid`` the string the binary checks in ``fmi2Instantiate``.
    variables : list of Variable
        In ``ModelVariables`` order.
    source_files : list of str
        The compilation units of ``sources/`` (``CoSimulation/SourceFiles``).
    experiment : dict
        ``DefaultExperiment`` attributes (``startTime``, ``stopTime``, ``stepSize``).
    units, enumerations
        The ``UnitDefinitions`` and ``TypeDefinitions`` the variables use.

    Raises
    ------
    ValueError
        Duplicate names or value references, an unknown unit, type or dependency.
    """
    _check(variables, units, enumerations)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid, "description": description,
        "version": version, "generationTool": generation_tool, "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0"})
    cs = _sub(root, "CoSimulation", modelIdentifier=identifier, needsExecutionTool="false",
              canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
              maxOutputDerivativeOrder="0", canRunAsynchronuously="false",
              canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="false",
              canGetAndSetFMUstate="false", canSerializeFMUstate="false", providesDirectionalDerivative="false")
    files = _sub(cs, "SourceFiles")
    for f in source_files:
        _sub(files, "File", name=f)
    if units:
        ud = _sub(root, "UnitDefinitions")
        for u in units:
            _sub(_sub(ud, "Unit", name=u.name), "BaseUnit", **{k: str(e) for k, e in u.exponents})
    if enumerations:
        td = _sub(root, "TypeDefinitions")
        for e in enumerations:
            en = _sub(_sub(td, "SimpleType", name=e.name), "Enumeration")
            for name, value, desc in e.items:
                _sub(en, "Item", name=name, value=str(value), description=desc)
    cats = _sub(root, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        _sub(cats, "Category", name=name, description=desc)
    _sub(root, "DefaultExperiment", **{k: real_text(v) for k, v in experiment.items()})
    mv = _sub(root, "ModelVariables")
    for v in variables:
        sv = _sub(mv, "ScalarVariable", name=v.name, valueReference=str(v.vr), description=v.description,
                  causality=v.causality, variability=v.variability, initial=v.initial)
        start = None if v.start is None else (str(int(v.start)) if v.kind == "Enumeration" else real_text(v.start))
        _sub(sv, v.kind, declaredType=v.declared_type, unit=v.unit, start=start)
    index = {v.name: k for k, v in enumerate(variables, start=1)}
    ms = _sub(root, "ModelStructure")
    outputs = [(index[v.name], v) for v in variables if v.causality == "output"]
    if outputs:
        out = _sub(ms, "Outputs")
        for k, v in outputs:
            deps = None if v.depends is None else " ".join(str(index[d]) for d in v.depends)
            _sub(out, "Unknown", index=str(k), dependencies=deps)
        init = _sub(ms, "InitialUnknowns")
        for k, v in outputs:
            if v.initial in (None, "calculated", "approx"):
                _sub(init, "Unknown", index=str(k))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _check(variables: Sequence[Variable], units: Sequence[Unit], enumerations: Sequence[Enumeration]) -> None:
    """Names and value references unique (per base type), units, types and dependencies known."""
    names, refs = set(), set()
    unit_names, type_names = {u.name for u in units}, {e.name for e in enumerations}
    for v in variables:
        if v.name in names:
            raise ValueError(f"fmu: variable name {v.name!r} used twice")
        names.add(v.name)
        base = "Integer" if v.kind == "Enumeration" else v.kind
        if (base, v.vr) in refs:
            raise ValueError(f"fmu: {base} value reference {v.vr} used twice ({v.name})")
        refs.add((base, v.vr))
        if v.unit is not None and v.unit not in unit_names:
            raise ValueError(f"fmu: {v.name}: unit {v.unit!r} is not defined")
        if v.kind == "Enumeration" and v.declared_type not in type_names:
            raise ValueError(f"fmu: {v.name}: enumeration type {v.declared_type!r} is not defined")
    by_name = {v.name: v for v in variables}
    for v in variables:
        for d in v.depends or ():
            if d not in by_name or by_name[d].causality != "input":
                raise ValueError(f"fmu: {v.name} depends on {d!r}, which is not an input")
