"""What the cases of one build design share: the check, and where each runtime value goes.

A case of a sweep is its build design (:mod:`.builds`) with its *runtime keys* (initial
states, parameters that only plants use: :func:`.builds.runtime_key`) set to the case's
values. Two facts make such a case cheap:

1. The check (Lemma 4, Theorem 1; :func:`mascot.verify.check.check_design`) reads none
   of them: it uses the graph, the gains, the observer, the analysis constants, F, G and
   the leader, while the plant-only parameters enter only Δf and d
   (:func:`mascot.symbolic.plant.plant_parameters`) and the initial states only the
   simulation. So the check's columns are computed once per build design.
2. The compiled simulator's runtime inputs (x(0) and the plants' parameter table,
   :func:`mascot.simulate.compiled.runtime_inputs.runtime_inputs`) copy those values into fixed slots.
   :func:`plan_runtime` finds the slots by loading the build design twice more, with
   distinct probe values at every runtime key, and records where each value lands; every
   other slot must keep the build design's value, and both probe designs must give the
   build design's check columns (a guard on fact 1, for this design). If anything does
   not fit, there is no plan and every case takes the full path.

A case's value is used directly only where the loader would take it as it is: an ``int``
or ``float`` (not ``bool``) inside the magnitude limits (0 or 1e-12 ... 1e12,
:func:`mascot.design.values.as_magnitude`) for a number, a list of them of the build
design's length for a whole initial state. Any other value, and any run that does not finish
cleanly, goes through the loader and the full simulation (:func:`.run.run_case`), which
gives the loader's error or the divergence message.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mascot.kernel.errors import DesignError
from mascot.design.values import as_magnitude

__all__ = ["RuntimePlan", "plan_runtime", "PROBE_START"]

#: The first probe value (then steps of 0.5; the second probe adds 0.25): exact binary
#: fractions, far from a design's usual values (a collision is detected, never trusted).
PROBE_START = 4096.0


@dataclass(frozen=True)
class RuntimePlan:
    """The runtime inputs of a build design and where each runtime key's values go.

    Attributes
    ----------
    keys : tuple of str
        The runtime keys, in the order their values are concatenated.
    lengths : tuple of int
        Per key, 0 for a number, else the length of its list.
    x0, p : ndarray
        The build design's initial states and plant parameter table.
    names : tuple of tuple of str
        The parameter names per agent (:class:`mascot.simulate.compiled.runtime_inputs.RuntimeInputs`).
    x0_dest, x0_src, p_dest, p_src : ndarray of int
        ``x0[x0_dest] = values[x0_src]`` (and the same for p), ``values`` the keys' values
        concatenated.
    check : dict
        The check columns of the build design (:func:`.rows.check_fields`).
    shape : (int, int)
        N agents, m outputs.
    t_final, step : float
        The build design's ``[simulation]`` horizon and step (runtime keys cannot change them).
    """

    keys: tuple[str, ...]
    lengths: tuple[int, ...]
    x0: np.ndarray
    p: np.ndarray
    names: tuple[tuple[str, ...], ...]
    x0_dest: np.ndarray
    x0_src: np.ndarray
    p_dest: np.ndarray
    p_src: np.ndarray
    check: dict[str, Any]
    shape: tuple[int, int]
    t_final: float
    step: float

    def inputs(self, values: Mapping[str, Any]):
        """The runtime inputs of the case with these ``values`` (by key).

        Parameters
        ----------
        values : mapping
            The case's values by key (:attr:`.cases.Case.values`).

        Returns
        -------
        RuntimeInputs or None
            None when a value is not plain (module docstring): the case takes the full path.
        """
        from mascot.simulate.compiled.runtime_inputs import RuntimeInputs

        flat: list[float] = []
        for key, n in zip(self.keys, self.lengths):
            v = _plain_numbers(values.get(key), n)
            if v is None:
                return None
            flat += v
        vec = np.asarray(flat, dtype=float)
        x0, p = self.x0.copy(), self.p.copy()
        x0[self.x0_dest] = vec[self.x0_src]
        p[self.p_dest] = vec[self.p_src]
        return RuntimeInputs(x0, p, self.names)


def _number(v: Any) -> float | None:
    """``v`` as a float if the loader would take it as it is anywhere (finite, 0 or 1e-12 ... 1e12), else None."""
    if type(v) not in (int, float):  # bool, str, None, lists: not plain
        return None
    try:
        return as_magnitude(v, "value")  # an initial state takes any |x| <= 1e12: a tiny one takes the full path
    except DesignError:
        return None


def _plain_numbers(v: Any, n: int) -> list[float] | None:
    """``v`` as a list of floats when it is a plain number (n = 0) or a list of n of them; else None."""
    if n == 0:
        x = _number(v)
        return None if x is None else [x]
    if type(v) is not list or len(v) != n:
        return None
    out = [_number(e) for e in v]
    return None if any(x is None for x in out) else out  # type: ignore[misc]


def _value_at(doc: Any, parts: tuple) -> Any:
    for p in parts:
        doc = doc[p]
    return doc


def _slots(base: np.ndarray, probes: list[np.ndarray], values: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """(dest, src) with probe[dest] == value[src] in every probe and the rest equal to base; None if not so."""
    dest, src = [], []
    for j in range(base.size):
        hits = [np.flatnonzero(val == pr[j]) for pr, val in zip(probes, values)]
        if all(h.size == 1 for h in hits) and len({int(h[0]) for h in hits}) == 1:
            dest.append(j)
            src.append(int(hits[0][0]))
        elif not all(pr[j] == base[j] for pr in probes):
            return None
    return np.asarray(dest, dtype=np.intp), np.asarray(src, dtype=np.intp)


def plan_runtime(build_text: str, keys: Sequence[str]) -> RuntimePlan | None:
    """The :class:`RuntimePlan` of a build design for the runtime keys its cases vary.

    Parameters
    ----------
    build_text : str
        The build design's TOML text (:attr:`.cases.Case.build`).
    keys : sequence of str
        The varied keys that are runtime inputs (:attr:`.cases.Case.runtime_keys`).

    Returns
    -------
    RuntimePlan or None
        None when a key's base value is not plain numbers, a probe design is refused by
        the loader, a probe changes the check columns, or a slot does not fit (see the
        module docstring): the cases then take the full path.

    Raises
    ------
    DesignError
        The build design itself does not load.
    """
    import tomli_w

    from mascot.simulate.compiled.runtime_inputs import runtime_inputs
    from mascot.kernel.errors import DesignError
    from mascot.design.loader import loads_design
    from mascot.verify.check import check_design
    from .keys import parse_key, set_key
    from .rows import check_fields

    keys = tuple(keys)
    design = loads_design(build_text, source="sweep build design")
    check = check_fields(check_design(design))
    base = runtime_inputs(design)
    doc = tomllib.loads(build_text)
    lengths = []
    for key in keys:
        try:
            v = _value_at(doc, parse_key(key))
        except (KeyError, IndexError, TypeError, DesignError):
            return None
        n = len(v) if type(v) is list else 0
        if _plain_numbers(v, n) is None:
            return None
        lengths.append(n)
    size = sum(max(n, 1) for n in lengths)
    probes_x0, probes_p, values = [], [], []
    for shift in (0.0, 0.25):
        vec = PROBE_START + 0.5 * np.arange(size) + shift
        pdoc, at = copy.deepcopy(doc), 0
        for key, n in zip(keys, lengths):
            set_key(pdoc, key, vec[at:at + n].tolist() if n else float(vec[at]))
            at += max(n, 1)
        try:
            probe = loads_design(tomli_w.dumps(pdoc), source="sweep probe design")
        except DesignError:
            return None
        if check_fields(check_design(probe)) != check:
            return None
        inp = runtime_inputs(probe)
        probes_x0.append(inp.x0)
        probes_p.append(inp.p)
        values.append(vec)
    xs = _slots(base.x0, probes_x0, values)
    ps = _slots(base.p, probes_p, values)
    if xs is None or ps is None:
        return None
    return RuntimePlan(keys, tuple(lengths), base.x0, base.p, base.names, xs[0], xs[1], ps[0], ps[1], check,
                       (len(design.agents), design.system.dim), float(design.simulation.t_final),
                       float(design.simulation.step))
