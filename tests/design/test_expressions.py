"""Tests of mascot.design.expressions, the whitelisting expression parser.

References are the same formulas written by hand with :mod:`math` / numpy and
evaluated at random points; nothing is compared against the parser's own output.
"""

from __future__ import annotations

import ast
import inspect
import math

import casadi
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot.kernel.errors import DesignError
from mascot.design import expressions
from mascot.design.expressions import (
    ALLOWED_FUNCTIONS,
    MAX_DEPTH,
    MAX_LENGTH,
    parse_expression,
    parse_matrix,
    parse_vector,
)

T = casadi.SX.sym("t")
X1 = casadi.SX.sym("x1", 3)
X2 = casadi.SX.sym("x2", 3)
PARAMS = {"I_phi": 1.5, "I_theta": 2.25, "I_psi": 0.75, "a": 0.3}
SCALARS = {"t": T, **PARAMS}
VECTORS = {"x1": X1, "x2": X2}
KEY = "system.F[1]"
RNG = np.random.default_rng(20240611)
POINTS = [(RNG.uniform(-2, 2), RNG.uniform(-2, 2, 3), RNG.uniform(-2, 2, 3)) for _ in range(6)]


def parse(text, key=KEY):
    return parse_expression(text, scalars=SCALARS, vectors=VECTORS, key=key)


def evaluate(expr, t, x1, x2):
    """Numeric value of an SX expression of (t, x1, x2): a float when 1x1, else an array."""
    value = np.array(casadi.Function("f", [T, X1, X2], [expr])(t, x1, x2))
    return value.item() if expr.shape == (1, 1) else value


def rejected(text, fragment, key=KEY):
    """Assert that ``text`` is rejected with ``fragment`` in the message and ``key`` carried."""
    with pytest.raises(DesignError) as info:
        parse(text, key=key)
    assert fragment in info.value.message
    assert info.value.key == key
    return info.value


P = PARAMS
REFERENCES = [
    ("2*sin(t) + 15", lambda t, v, w: 2 * math.sin(t) + 15),
    ("0.1*x2[0]", lambda t, v, w: 0.1 * w[0]),
    ("x2[1]*x2[2]*(I_theta - I_psi)/I_phi",
     lambda t, v, w: w[1] * w[2] * (P["I_theta"] - P["I_psi"]) / P["I_phi"]),
    ("cos(t)", lambda t, v, w: math.cos(t)),
    ("tan(0.5*t)", lambda t, v, w: math.tan(0.5 * t)),
    ("asin(0.5*sin(t))", lambda t, v, w: math.asin(0.5 * math.sin(t))),
    ("acos(0.5*cos(x1[0]))", lambda t, v, w: math.acos(0.5 * math.cos(v[0]))),
    ("atan(x1[1])", lambda t, v, w: math.atan(v[1])),
    ("atan2(x1[0], x1[1])", lambda t, v, w: math.atan2(v[0], v[1])),
    ("sinh(t) + cosh(x1[2]) - tanh(x2[0])",
     lambda t, v, w: math.sinh(t) + math.cosh(v[2]) - math.tanh(w[0])),
    ("exp(-a*t)", lambda t, v, w: math.exp(-P["a"] * t)),
    ("log(1 + x2[0]**2)", lambda t, v, w: math.log(1 + w[0] ** 2)),
    ("log10(1 + x2[1]**2)", lambda t, v, w: math.log10(1 + w[1] ** 2)),
    ("sqrt(1 + x1[1]**2)", lambda t, v, w: math.sqrt(1 + v[1] ** 2)),
    ("abs(x1[0]) * sign(x1[1])", lambda t, v, w: abs(v[0]) * np.sign(v[1])),
    ("min(x1[0], x2[0]) + max(x1[1], x2[1])", lambda t, v, w: min(v[0], w[0]) + max(v[1], w[1])),
    ("floor(3*t) - ceil(3*x1[0])", lambda t, v, w: math.floor(3 * t) - math.ceil(3 * v[0])),
    ("2*pi*t + e", lambda t, v, w: 2 * math.pi * t + math.e),
    ("-x1[0]**2", lambda t, v, w: -(v[0] ** 2)),
    ("x1[0]**-2", lambda t, v, w: v[0] ** -2),
    ("t - x1[0] - x1[1]", lambda t, v, w: (t - v[0]) - v[1]),
    ("t / x1[0] / x1[1]", lambda t, v, w: (t / v[0]) / v[1]),
    ("--t + +t", lambda t, v, w: 2 * t),
    ("(t + 1)*(x1[2] - 2)", lambda t, v, w: (t + 1) * (v[2] - 2)),
    ("x1[0]**2**1", lambda t, v, w: v[0] ** 2),
    ("abs(x1[0])**t", lambda t, v, w: abs(v[0]) ** t),
]


@pytest.mark.parametrize(("text", "reference"), REFERENCES, ids=[r[0] for r in REFERENCES])
def test_matches_hand_written_reference(text, reference):
    expr = parse(text)
    assert expr.shape == (1, 1)
    for t, x1, x2 in POINTS:
        want = reference(t, x1, x2)
        got = (evaluate(expr, t, x1, x2))
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_every_function_is_covered_by_a_reference():
    used = {node.func.id for text, _ in REFERENCES for node in ast.walk(ast.parse(text, mode="eval"))
            if isinstance(node, ast.Call)}
    assert used == set(ALLOWED_FUNCTIONS)


@pytest.mark.parametrize(("text", "value"), [
    ("-2**2", -4), ("2**3**2", 512), ("2*3 + 4", 10), ("2*(3 + 4)", 14), ("8/4/2", 1),
    ("2 - 3 - 4", -5), ("2**-1", 0.5), ("(-2)**2", 4), ("1e3", 1000), ("  7  ", 7),
    ("(1 +\n 2)", 3), ("2**64", 2.0 ** 64), ("1e15", 1e15), (0, 0), (2.5, 2.5), (-3, -3),
    (np.float64(0.25), 0.25), (np.int64(4), 4),
])
def test_constant_values_and_precedence(text, value):
    assert float(casadi.DM(parse(text))) == value


def test_parameters_are_numbers_and_time_is_symbolic():
    expr = parse("I_phi*t")
    assert (evaluate(expr, 2.0, np.zeros(3), np.zeros(3))) == pytest.approx(3.0)
    assert casadi.depends_on(expr, T)


def test_long_flat_sum_and_moderate_nesting_are_accepted():
    assert (evaluate(parse(" + ".join(["t"] * 300)), 0.5, np.zeros(3), np.zeros(3))) == 150
    nested = "sin(" * 20 + "t" + ")" * 20
    want = 0.7
    for _ in range(20):
        want = math.sin(want)
    assert (evaluate(parse(nested), 0.7, np.zeros(3), np.zeros(3))) == pytest.approx(want)


@pytest.mark.parametrize(("text", "fragment"), [
    ("x.__class__", "attribute access 'x.__class__'"),
    ("t.real", "attribute access"),
    ("__builtins__", "dunder name '__builtins__'"),
    ("__import__('os')", "function '__import__' is not allowed"),
    ("eval(t)", "function 'eval' is not allowed in \"eval(t)\" (allowed: abs, acos, asin, atan,"),
    ("t(1)", "'t' is not a function"),
    ("sin(t)(t)", "call of 'sin(t)' is not allowed"),
    ("x1[0].conj()", "call of 'x1[0].conj' is not allowed"),
    ("lambda: 1", "lambda"),
    ("[t for t in x1]", "comprehension"),
    ("sum(t for t in x1)", "function 'sum' is not allowed"),
    ("(t for t in x1)", "comprehension"),
    ("t if t else 1", "conditional expression"),
    ("t < 1", "comparison"),
    ("t and 1", "boolean operator"),
    ("not t", "operator 'not'"),
    ("~t", "operator '~'"),
    ("t // 2", "operator '//'"),
    ("t % 2", "operator '%'"),
    ("t ^ 2", "operator '^'"),
    ("t @ t", "operator '@'"),
    ("t << 1", "operator '<<'"),
    ("(t := 1)", "assignment expression"),
    ("[t, 1]", "list"),
    ("(t, 1)", "tuple"),
    ("{t}", "set"),
    ("{1: t}", "dict"),
    ("sin(x=t)", "keyword arguments"),
    ("sin(**{'x': t})", "keyword arguments"),
    ("sin(*x1)", "starred arguments"),
    ("f'{t}'", "f-string"),
    ("'abc'", "string literal"),
    ("b'abc'", "bytes literal"),
    ("True", "boolean literal"),
    ("1j", "complex literal"),
    ("None", "literal None"),
    ("...", "literal"),
    ("foo", "unknown name 'foo'"),
    ("x1", "(allowed: x1[0..2])"),
    ("sin", "function 'sin' must be called"),
    ("t[0]", "(only vectors can be indexed: x1[0..2], x2[0..2])"),
    ("sin(t)[0]", "subscript"),
    ("x2[-1]", "index '-1' of 'x2' is not allowed"),
    ("x2[3]", "allowed: x2[0..2]"),
    ("x2[0:2]", "allowed: x2[0..2]"),
    ("x2[t]", "allowed: x2[0..2]"),
    ("x2[1.0]", "allowed: x2[0..2]"),
    ("x2[True]", "allowed: x2[0..2]"),
    ("x2[0, 1]", "allowed: x2[0..2]"),
    ("x2[0][0]", "subscript"),
    ("atan2(t)", "function 'atan2' takes 2 arguments, found 1"),
    ("sin()", "function 'sin' takes 1 argument, found 0"),
    ("sin(t, t)", "found 2"),
    ("1e400", "not finite"),
    ("1e16", "exceeds 1e+15"),
    ("10000000000000000", "exceeds 1e+15"),
    ("2**65", "exponent 65 exceeds 64"),
    ("t**-65", "exponent 65 exceeds 64"),
    ("t**(-(100))", "exponent 100 exceeds 64"),
    ("", "empty expression"),
    ("   \n ", "empty expression"),
    ("2*+", "invalid syntax"),
    ("sin(t", "invalid syntax"),
    ("t t", "invalid syntax"),
    ("t = 1", "invalid syntax"),
    ("import os", "invalid syntax"),
    ("t\x00", "invalid syntax"),
    ("(" * 300 + "t" + ")" * 300, "invalid syntax"),
    ("sin(" * (MAX_DEPTH + 1) + "t" + ")" * (MAX_DEPTH + 1), f"nested deeper than {MAX_DEPTH}"),
    ("-" * 3000 + "t", "expression"),
    ("+".join(["t"] * 600), "more than 2000 syntax nodes"),
    ("t" + " " * MAX_LENGTH + "+ 1", f"longer than {MAX_LENGTH} characters"),
], ids=lambda v: repr(v)[:30])
def test_rejected_constructs(text, fragment):
    rejected(text, fragment)


def test_unknown_name_lists_allowed_names_sorted():
    error = rejected("2*foo + t", "unknown name 'foo' in \"2*foo + t\"")
    assert error.message.endswith(
        "(allowed: a, e, I_phi, I_psi, I_theta, pi, t, x1[0..2], x2[0..2])")
    assert str(error).startswith(f"{KEY}: ")


@pytest.mark.parametrize("value", [None, True, [1], {"a": 1}, b"t", float("nan"), float("inf"), 1e20, 10**400])
def test_rejected_non_string_values(value):
    with pytest.raises(DesignError) as info:
        parse(value)
    assert info.value.key == KEY


@pytest.mark.parametrize(("scalars", "vectors", "fragment"), [
    ({"pi": 1.0}, {}, "clashes"),
    ({"sin": 1.0}, {}, "clashes"),
    ({}, {"e": X1}, "clashes"),
    ({"2x": 1.0}, {}, "not a usable identifier"),
    ({"lambda": 1.0}, {}, "not a usable identifier"),
    ({"__x": 1.0}, {}, "not a usable identifier"),
    ({1: 1.0}, {}, "not a usable identifier"),
    ({"a": float("nan")}, {}, "finite number"),
    ({"a": True}, {}, "finite number"),
    ({"a": X1}, {}, "1x1 SX"),
    ({"a": "1"}, {}, "1x1 SX"),
    ({"t": T}, {"t": X1}, "not also a scalar"),
    ({}, {"v": [1, 2]}, "SX vector"),
    ({}, {"v": casadi.SX.sym("M", 2, 2)}, "SX vector"),
    (None, {}, "mappings"),
])
def test_rejected_contexts(scalars, vectors, fragment):
    with pytest.raises(DesignError) as info:
        parse_expression("1", scalars=scalars, vectors=vectors, key=KEY)
    assert fragment in info.value.message
    assert info.value.key == KEY


def test_vector_with_no_vectors_and_empty_vector():
    with pytest.raises(DesignError, match="none"):
        parse_expression("t[0]", scalars={"t": T}, vectors={}, key=KEY)
    with pytest.raises(DesignError, match=r"z \(empty\)"):
        parse_expression("z[0]", scalars={}, vectors={"z": casadi.SX(0, 1)}, key=KEY)


def test_parse_vector_values_and_keys():
    vec = parse_vector(["t", "x1[0]*2", 0], scalars=SCALARS, vectors=VECTORS, key="F", length=3)
    assert vec.shape == (3, 1)
    got = evaluate(vec, 0.5, np.array([1.0, 2.0, 3.0]), np.zeros(3)).ravel()
    np.testing.assert_allclose(got, [0.5, 2.0, 0.0])
    assert parse_vector([], scalars=SCALARS, vectors=VECTORS, key="F").shape == (0, 1)
    with pytest.raises(DesignError) as info:
        parse_vector(["t", "foo"], scalars=SCALARS, vectors=VECTORS, key="F")
    assert info.value.key == "F[2]" and "unknown name 'foo'" in info.value.message


@pytest.mark.parametrize(("texts", "fragment"), [
    (["t", "t"], "expected 3 expressions, found 2"),
    ("t", "expected a list of expressions, found str"),
    (5, "found int"),
])
def test_parse_vector_rejects_wrong_length_and_type(texts, fragment):
    with pytest.raises(DesignError) as info:
        parse_vector(texts, scalars=SCALARS, vectors=VECTORS, key="F", length=3)
    assert fragment in info.value.message and info.value.key == "F"


def test_parse_matrix_values_and_keys():
    mat = parse_matrix([["1", "t"], [0, "x1[0]*x2[1]"]], scalars=SCALARS, vectors=VECTORS,
                       key="G", shape=(2, 2))
    got = evaluate(mat, 3.0, np.array([2.0, 0, 0]), np.array([0, 5.0, 0]))
    np.testing.assert_allclose(got, [[1.0, 3.0], [0.0, 10.0]])
    assert parse_matrix([], scalars=SCALARS, vectors=VECTORS, key="G").shape == (0, 0)
    with pytest.raises(DesignError) as info:
        parse_matrix([["1", "t"], ["x2[9]", "0"]], scalars=SCALARS, vectors=VECTORS, key="G")
    assert info.value.key == "G[2][1]" and "x2[0..2]" in info.value.message


@pytest.mark.parametrize(("rows", "shape", "fragment", "key"), [
    ([["1", "2"], ["3"]], None, "expected 2 entries like row 1, found 1 entries in row 2", "G"),
    ([["1", "2"], ["3", "4"]], (3, 2), "expected a 3x2 matrix, found 2 rows", "G"),
    ([["1", "2"], ["3", "4"]], (2, 3), "expected a 2x3 matrix, found 2 entries in row 1", "G"),
    (["12", "34"], None, "expected a row of expressions, found str", "G[1]"),
    ("1", None, "expected a list of rows, found str", "G"),
])
def test_parse_matrix_rejects_ragged_and_wrong_shape(rows, shape, fragment, key):
    with pytest.raises(DesignError) as info:
        parse_matrix(rows, scalars=SCALARS, vectors=VECTORS, key="G", shape=shape)
    assert fragment in info.value.message and info.value.key == key


def test_module_never_evaluates_text():
    tree = ast.parse(inspect.getsource(expressions))
    calls = {node.func.id for node in ast.walk(tree)
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)}
    assert not calls & {"eval", "exec", "compile", "__import__", "getattr"}


def _parse_or_design_error(text):
    """The fuzz contract: an SX of shape (1, 1), or a DesignError carrying the key."""
    try:
        expr = parse(text, key="fuzz")
    except DesignError as error:
        assert error.key == "fuzz"
        return
    assert isinstance(expr, casadi.SX) and expr.shape == (1, 1)


TOKENS = ["t", "x1", "x2", "I_phi", "pi", "e", "sin", "atan2", "min", "eval", "foo", "0", "1",
          "2", "1.5", "1e400", "65", "-1", "+", "-", "*", "/", "**", "//", "%", "(", ")", "[",
          "]", ",", ":", "__", "__class__", ".", "lambda", " ", "'", '"', "if", "else", "=",
          "<", "and", "not", "@", "j", "{", "}", "\n", "*x1", "x=", "f'"]


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.text(max_size=80), st.none(), st.booleans(), st.integers(),
                 st.floats(), st.lists(st.integers(), max_size=3)))
def test_fuzz_arbitrary_input(text):
    _parse_or_design_error(text)


@settings(max_examples=500, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=25).map("".join))
def test_fuzz_token_soup(text):
    _parse_or_design_error(text)


ATOMS = st.sampled_from(["t", "a", "pi", "e", "x1[0]", "x2[2]", "x2[3]", "x2[-1]", "x1", "0", "2",
                         "1e400", "1e16", "65", "True", "'s'", "1j", "foo", "__class__", "sin",
                         "(lambda: t)", "[t]", "f'{t}'"])
OPERATORS = st.sampled_from(["+", "-", "*", "/", "**", "//", "%", "@", "<", " and ", " if t else "])
FUNCTIONS = st.sampled_from(["sin", "atan2", "min", "sqrt", "eval", "getattr", "t", "(sin)", "x1.sum"])


def _compound(inner):
    return st.one_of(
        st.tuples(inner, OPERATORS, inner).map(lambda p: f"({p[0]}{p[1]}{p[2]})"),
        st.tuples(st.sampled_from(["-", "+", "~", "not "]), inner).map("".join),
        st.tuples(FUNCTIONS, st.lists(inner, max_size=3)).map(lambda p: f"{p[0]}({', '.join(p[1])})"),
        st.tuples(inner, st.sampled_from([".__class__", "[0]", "[0:1]", "(t)"])).map("".join),
    )


@settings(max_examples=400, deadline=None)
@given(st.recursive(ATOMS, _compound, max_leaves=30))
def test_fuzz_structured_expressions(text):
    _parse_or_design_error(text)
