"""Math expressions from design files, parsed into CasADi SX by a whitelisting parser.

A design file writes model terms as strings (``"2*sin(t) + 15"``,
``"x2[1]*x2[2]*(I_theta - I_psi)/I_phi"``). They are read with :func:`ast.parse`
(``mode="eval"``) and the syntax tree is walked node by node, building SX from the
constructs listed below; the text is never evaluated as Python. Anything else is a
:class:`~mascot.kernel.errors.DesignError` carrying the key of the offending value.

Grammar
-------
number
    An int or float literal (``2``, ``0.5``, ``1e-3``), finite, ``|value| <= 1e15``.
    Not booleans, complex numbers or strings. Where a string is expected, a bare
    number (TOML ``0``) is accepted as a constant expression.
operators
    ``+ - * / **`` and unary ``+ -``, with Python's precedence and parentheses:
    ``-2**2 == -4`` and ``2**3**2 == 512``. A constant exponent (a number, possibly
    signed, or a constant subexpression such as ``2**2**2**2``) is bounded by
    ``|exponent| <= 64``. ``// % @`` and bit operators are errors.
finite constants
    A constant subexpression must evaluate to a finite number: ``1/0``, ``exp(1000)``,
    ``sqrt(-1)`` are errors.
names
    The scalars of the context (the time ``t``, the model parameters) and the
    constants ``pi`` and ``e``. A context name may not equal a constant or function.
vector elements
    ``x2[0]``: only on the vectors of the context, with a non-negative integer literal
    index below the vector's length (counted from 0, as in Python). No slices,
    negative or computed indices.
function calls
    By bare name, positional arguments only, exact number of arguments:
    ``sin cos tan asin acos atan sinh cosh tanh exp log log10 sqrt abs sign floor
    ceil`` (one argument) and ``atan2 min max`` (two).
limits
    At most 4000 characters, 2000 syntax-tree nodes and a nesting depth of 60 (the
    left operand of a binary operator does not nest, so ``a + b + c + ...`` is flat).

Everything else (attributes, subscripts of other things, comparisons, boolean
operators, conditional expressions, lambdas, comprehensions, strings, f-strings,
keyword or starred arguments, ...) is rejected with a one-line message naming it.
"""

from __future__ import annotations

import ast
import keyword
import math
import numbers
import operator
import unicodedata
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence

import casadi

from mascot.kernel.errors import DesignError

__all__ = ["ALLOWED_FUNCTIONS", "CONSTANTS", "MAX_LENGTH", "MAX_NODES", "MAX_DEPTH", "MAX_LITERAL",
           "MAX_EXPONENT", "check_name", "names_in", "parse_expression", "parse_vector", "parse_matrix"]

ALLOWED_FUNCTIONS: dict[str, tuple[int, Callable[..., casadi.SX]]] = {
    "sin": (1, casadi.sin), "cos": (1, casadi.cos), "tan": (1, casadi.tan),
    "asin": (1, casadi.asin), "acos": (1, casadi.acos), "atan": (1, casadi.atan),
    "atan2": (2, casadi.atan2),
    "sinh": (1, casadi.sinh), "cosh": (1, casadi.cosh), "tanh": (1, casadi.tanh),
    "exp": (1, casadi.exp), "log": (1, casadi.log), "log10": (1, casadi.log10),
    "sqrt": (1, casadi.sqrt), "abs": (1, casadi.fabs), "sign": (1, casadi.sign),
    "min": (2, casadi.fmin), "max": (2, casadi.fmax),
    "floor": (1, casadi.floor), "ceil": (1, casadi.ceil),
}
"""Function name -> (number of arguments, CasADi function)."""

CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}
"""Named constants usable in every expression."""

MAX_LENGTH = 4000   #: characters per expression
MAX_NODES = 2000    #: syntax-tree nodes per expression
MAX_DEPTH = 60      #: nesting depth of the syntax tree
MAX_LITERAL = 1e15  #: bound on the magnitude of a numeric literal
MAX_EXPONENT = 64   #: bound on the magnitude of a constant exponent of ``**``

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_OPERATOR_SYMBOLS = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.BitAnd: "&",
                     ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>",
                     ast.Not: "not", ast.Invert: "~"}
_CONSTRUCTS = {ast.Attribute: "attribute access", ast.Lambda: "lambda", ast.IfExp: "conditional expression",
               ast.Compare: "comparison", ast.BoolOp: "boolean operator", ast.JoinedStr: "f-string",
               ast.NamedExpr: "assignment expression", ast.Starred: "starred argument", ast.List: "list",
               ast.Tuple: "tuple", ast.Set: "set", ast.Dict: "dict", **dict.fromkeys(
                   (ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp), "comprehension")}
_FUNCTION_LIST = ", ".join(sorted(ALLOWED_FUNCTIONS))


def _snippet(text: str, width: int = 60) -> str:
    """Return ``text`` on one line, shortened to ``width`` characters, control characters escaped."""
    text = " ".join(text.split())
    if not text.isprintable():
        text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return text if len(text) <= width else text[: width - 3] + "..."


def _to_float(value: numbers.Real) -> float:
    """Return ``float(value)``, or inf when it is too large for a float."""
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _indexed(name: str, length: int) -> str:
    """Describe the allowed elements of a vector, e.g. ``x2[0..2]``."""
    return f"{name}[0]" if length == 1 else f"{name}[0..{length - 1}]" if length else f"{name} (empty)"


def check_name(name: object, kind: str, key: str) -> None:
    """Reject a context name (a parameter) that no expression could spell or that clashes
    with a built-in constant or function; the DesignError names ``kind`` and carries ``key``."""
    if (not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name)
            or name.startswith("__") or unicodedata.normalize("NFKC", name) != name):
        raise DesignError(f"{kind} name {_snippet(repr(name))} is not a usable identifier "
                          "(letters, digits and _, not starting with a digit or __)", key=key)
    if name in CONSTANTS or name in ALLOWED_FUNCTIONS:
        raise DesignError(f"{kind} name '{name}' clashes with a built-in constant or function", key=key)


class _Namespace:
    """The validated names of a parse: scalars as 1x1 SX, vectors as SX vectors."""

    def __init__(self, scalars: Mapping, vectors: Mapping, key: str):
        if not isinstance(scalars, Mapping) or not isinstance(vectors, Mapping):
            raise DesignError("scalars and vectors must be mappings of names", key=key)
        self.scalars: dict[str, casadi.SX] = {}
        for name, value in scalars.items():
            check_name(name, "scalar", key)
            number = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if number and math.isfinite(_to_float(value)):
                value = casadi.SX(_to_float(value))
            if not (isinstance(value, casadi.SX) and value.shape == (1, 1)):
                raise DesignError(f"scalar '{name}' must be a finite number or a 1x1 SX, "
                                  f"found {_snippet(repr(value))}", key=key)
            self.scalars[name] = value
        self.vectors: dict[str, casadi.SX] = dict(vectors)
        for name, value in self.vectors.items():
            check_name(name, "vector", key)
            if name in self.scalars or not (isinstance(value, casadi.SX) and value.is_vector()):
                raise DesignError(f"vector '{name}' must be an SX vector and not also a scalar, "
                                  f"found {_snippet(repr(value))}", key=key)
        self.vector_list = ", ".join(_indexed(n, v.numel()) for n, v in sorted(self.vectors.items()))
        self.allowed = ", ".join(sorted([*self.scalars, *CONSTANTS, *(
            _indexed(n, v.numel()) for n, v in self.vectors.items())], key=str.casefold))


class _Builder:
    """Walk the syntax tree of one expression and build its SX."""

    def __init__(self, text: str, names: _Namespace, key: str):
        self.text, self.names, self.key = text, names, key

    def error(self, message: str, hint: str | None = None) -> DesignError:
        """Return a DesignError quoting the expression, with an optional hint."""
        suffix = f" ({hint})" if hint else ""
        return DesignError(f'{message} in "{_snippet(self.text, 80)}"{suffix}', key=self.key)

    def segment(self, node: ast.AST) -> str:
        """Return the source text of ``node``, shortened."""
        return _snippet(ast.get_source_segment(self.text, node) or ast.unparse(node), 40)

    def build(self, node: ast.AST) -> casadi.SX:
        """Return the SX of ``node``, or raise DesignError."""
        handler = _HANDLERS.get(type(node))
        if handler is None:
            what = _CONSTRUCTS.get(type(node), f"construct {type(node).__name__}")
            raise self.error(f"{what} '{self.segment(node)}' is not allowed")
        return self._finite(node, handler(self, node))

    def _finite(self, node: ast.AST, value: casadi.SX) -> casadi.SX:
        """Return ``value``, refusing a constant that is not finite (``1/0``, ``exp(1000)``)."""
        if value.is_constant() and not math.isfinite(float(value)):
            raise self.error(f"'{self.segment(node)}' evaluates to {float(value)}", "only finite values")
        return value

    def _constant(self, node: ast.Constant) -> casadi.SX:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = {bool: "boolean ", complex: "complex ", str: "string ", bytes: "bytes "}.get(type(value), "")
            raise self.error(f"{kind}literal {self.segment(node)} is not allowed", "only real numbers")
        number = _to_float(value)
        if not abs(number) <= MAX_LITERAL:
            raise self.error(f"number {self.segment(node)} is not finite or exceeds {MAX_LITERAL:g}")
        return casadi.SX(number)

    def _name(self, node: ast.Name) -> casadi.SX:
        name = node.id
        if name.startswith("__"):
            raise self.error(f"dunder name '{name}' is not allowed")
        if name in self.names.scalars:
            return self.names.scalars[name]
        if name in CONSTANTS:
            return casadi.SX(CONSTANTS[name])
        if name in self.names.vectors:
            raise self.error(f"vector '{name}' must be indexed",
                             f"allowed: {_indexed(name, self.names.vectors[name].numel())}")
        if name in ALLOWED_FUNCTIONS:
            raise self.error(f"function '{name}' must be called, e.g. {name}(t)")
        raise self.error(f"unknown name '{name}'", f"allowed: {self.names.allowed}")

    def _unaryop(self, node: ast.UnaryOp) -> casadi.SX:
        op = _UNARY.get(type(node.op))
        if op is None:
            raise self.error(f"operator '{_OPERATOR_SYMBOLS.get(type(node.op), '?')}' is not allowed")
        return op(self.build(node.operand))

    def _binop(self, node: ast.BinOp) -> casadi.SX:
        # Walk the left spine iteratively, so long sums and products do not recurse.
        spine = []
        while isinstance(node, ast.BinOp):
            spine.append(node)
            node = node.left
        value = self.build(node)
        for binop in reversed(spine):
            op = _BINARY.get(type(binop.op))
            if op is None:
                raise self.error(f"operator '{_OPERATOR_SYMBOLS.get(type(binop.op), '?')}' is not allowed",
                                 "allowed: + - * / **")
            right = self.build(binop.right)
            if isinstance(binop.op, ast.Pow):
                self._check_exponent(binop.right, right)
            value = self._finite(binop, op(value, right))
        return value

    def _check_exponent(self, node: ast.AST, value: casadi.SX) -> None:
        """Bound a constant exponent, written (``x**1000``) or computed (``x**(2**10)``)."""
        literal = node
        while isinstance(literal, ast.UnaryOp):
            literal = literal.operand
        if isinstance(literal, ast.Constant) and abs(literal.value) > MAX_EXPONENT:
            raise self.error(f"exponent {self.segment(literal)} exceeds {MAX_EXPONENT}")
        if value.is_constant() and not abs(float(value)) <= MAX_EXPONENT:
            raise self.error(f"exponent '{self.segment(node)}' = {float(value):g} exceeds {MAX_EXPONENT}")

    def _call(self, node: ast.Call) -> casadi.SX:
        if not isinstance(node.func, ast.Name):
            raise self.error(f"call of '{self.segment(node.func)}' is not allowed",
                             "only functions called by name")
        name = node.func.id
        if name not in ALLOWED_FUNCTIONS:
            known = name in self.names.scalars or name in self.names.vectors or name in CONSTANTS
            message = f"'{name}' is not a function" if known else f"function '{name}' is not allowed"
            raise self.error(message, f"allowed: {_FUNCTION_LIST}")
        if node.keywords:
            raise self.error(f"keyword arguments in the call of '{name}' are not allowed")
        if any(isinstance(arg, ast.Starred) for arg in node.args):
            raise self.error(f"starred arguments in the call of '{name}' are not allowed")
        arity, function = ALLOWED_FUNCTIONS[name]
        if len(node.args) != arity:
            raise self.error(f"function '{name}' takes {arity} argument{'s' * (arity > 1)}, "
                             f"found {len(node.args)}")
        return function(*[self.build(arg) for arg in node.args])

    def _subscript(self, node: ast.Subscript) -> casadi.SX:
        target = node.value
        if not (isinstance(target, ast.Name) and target.id in self.names.vectors):
            raise self.error(f"subscript '{self.segment(node)}' is not allowed",
                             f"only vectors can be indexed: {self.names.vector_list or 'none'}")
        vector, index = self.names.vectors[target.id], node.slice
        if not (isinstance(index, ast.Constant) and type(index.value) is int
                and 0 <= index.value < vector.numel()):
            raise self.error(f"index '{self.segment(index)}' of '{target.id}' is not allowed",
                             f"allowed: {_indexed(target.id, vector.numel())}, integer literals")
        return vector[index.value]


_HANDLERS = {ast.Constant: _Builder._constant, ast.Name: _Builder._name, ast.UnaryOp: _Builder._unaryop,
             ast.BinOp: _Builder._binop, ast.Call: _Builder._call, ast.Subscript: _Builder._subscript}


def _syntax_tree(text: str, quoted: str, key: str) -> ast.Expression:
    """Parse ``text`` with Python's parser, then bound its size and depth iteratively."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise DesignError(f"invalid syntax in {quoted}: {exc.msg}", key=key) from None
    except (ValueError, RecursionError, MemoryError):
        raise DesignError(f"expression {quoted} is too complex to parse", key=key) from None
    count, stack = 0, [(tree.body, 1)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise DesignError(f"expression {quoted} has more than {MAX_NODES} syntax nodes", key=key)
        if depth > MAX_DEPTH:
            raise DesignError(f"expression {quoted} is nested deeper than {MAX_DEPTH} levels", key=key)
        for child in ast.iter_child_nodes(node):
            flat = isinstance(node, ast.BinOp) and child is node.left and isinstance(child, ast.BinOp)
            stack.append((child, depth if flat else depth + 1))
    return tree


def _parse(text: object, names: _Namespace, key: str) -> casadi.SX:
    """Parse one expression (string or bare number) against validated names."""
    if isinstance(text, numbers.Real) and not isinstance(text, bool):
        number = _to_float(text)
        if not abs(number) <= MAX_LITERAL:
            raise DesignError(f"number {number:g} is not finite or exceeds {MAX_LITERAL:g}", key=key)
        return casadi.SX(number)
    if not isinstance(text, str):
        raise DesignError(f"expected an expression (a string or a number), "
                          f"found {type(text).__name__}", key=key)
    source = text.strip()
    quoted = f'"{_snippet(source, 80)}"'
    if not source:
        raise DesignError("empty expression", key=key)
    if len(source) > MAX_LENGTH:
        raise DesignError(f"expression {quoted} is longer than {MAX_LENGTH} characters", key=key)
    tree = _syntax_tree(source, quoted, key)
    try:
        return _Builder(source, names, key).build(tree.body)
    except (RuntimeError, MemoryError):  # RecursionError, or CasADi refusing an operation
        raise DesignError(f"expression {quoted} could not be built", key=key) from None


def _items(value: object, what: str, key: str) -> list:
    """Return ``value`` as a list, rejecting strings and non-sequences."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise DesignError(f"expected a {what}, found {type(value).__name__}", key=key)
    return list(value)


def parse_expression(text: str, *, scalars: Mapping[str, float | casadi.SX],
                     vectors: Mapping[str, casadi.SX], key: str) -> casadi.SX:
    """Parse one expression of a design file into a 1x1 SX.

    Parameters
    ----------
    text : str
        The expression, in the grammar of this module's docstring. A bare finite int
        or float is accepted as a constant.
    scalars : mapping of str to float or SX
        Names usable bare: symbols (``"t"``) and model parameters (numbers).
    vectors : mapping of str to SX
        Names usable only as ``name[i]``, with ``0 <= i < len``.
    key : str
        Key path of ``text`` in the design file, carried by every error.

    Returns
    -------
    SX
        The expression, shape (1, 1).

    Raises
    ------
    DesignError
        For anything outside the grammar; the only exception raised.
    """
    return _parse(text, _Namespace(scalars, vectors, key), key)


def parse_vector(texts: Sequence[str], *, scalars: Mapping[str, float | casadi.SX],
                 vectors: Mapping[str, casadi.SX], key: str, length: int | None = None) -> casadi.SX:
    """Parse a list of expressions into a column SX.

    Parameters are those of :func:`parse_expression`; ``length``, when given, is the
    required number of elements. An error in element ``i`` carries the key
    ``f"{key}[{i}]"``, elements counted from 1.

    Returns
    -------
    SX
        Shape (len(texts), 1).
    """
    names = _Namespace(scalars, vectors, key)
    items = _items(texts, "list of expressions", key)
    if length is not None and len(items) != length:
        raise DesignError(f"expected {length} expressions, found {len(items)}", key=key)
    elements = [_parse(text, names, f"{key}[{i + 1}]") for i, text in enumerate(items)]
    return casadi.vertcat(*elements) if elements else casadi.SX(0, 1)


def parse_matrix(rows: Sequence[Sequence[str]], *, scalars: Mapping[str, float | casadi.SX],
                 vectors: Mapping[str, casadi.SX], key: str,
                 shape: tuple[int, int] | None = None) -> casadi.SX:
    """Parse a list of rows of expressions into an SX matrix.

    Parameters are those of :func:`parse_expression`; ``shape``, when given, is the
    required (rows, columns). An error in row ``r``, column ``c`` carries the key
    ``f"{key}[{r}][{c}]"``, both counted from 1.

    Returns
    -------
    SX
        Shape (len(rows), len(rows[0])).
    """
    names = _Namespace(scalars, vectors, key)
    table = [_items(row, "row of expressions", f"{key}[{r + 1}]")
             for r, row in enumerate(_items(rows, "list of rows", key))]
    found_rows = len(table)
    if shape is not None and found_rows != shape[0]:
        raise DesignError(f"expected a {shape[0]}x{shape[1]} matrix, found {found_rows} rows", key=key)
    columns = shape[1] if shape is not None else len(table[0]) if table else 0
    for r, row in enumerate(table):
        if len(row) != columns:
            expected = f"a {shape[0]}x{shape[1]} matrix" if shape is not None else f"{columns} entries like row 1"
            raise DesignError(f"expected {expected}, found {len(row)} entries in row {r + 1}", key=key)
    if not found_rows or not columns:
        return casadi.SX(found_rows, columns)
    return casadi.vertcat(*[
        casadi.horzcat(*[_parse(text, names, f"{key}[{r + 1}][{c + 1}]") for c, text in enumerate(row)])
        for r, row in enumerate(table)])


def names_in(texts: Iterable[object]) -> frozenset[str]:
    """The bare names (``t``, parameters, ``x2``, function names) that ``texts`` use.

    Each string is read with :func:`ast.parse` only (never evaluated); bare numbers
    use no names. Meant for expressions the loader has already validated; a string
    that does not parse uses no names here.

    >>> sorted(names_in(["2*sin(t + ph) + 15", 0]))
    ['ph', 'sin', 't']
    """
    found: set[str] = set()
    for text in texts:
        if not isinstance(text, str):
            continue
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            continue
        found.update(node.id for node in ast.walk(tree) if isinstance(node, ast.Name))
    return frozenset(found)
