"""Hostile and broken design files (issue 8): a one-line DesignError naming the key, never more.

The corpus ``tests/data/bad/`` holds one design file per defect; its first line
``# expect: KEY: FRAGMENT`` states the key path and a fragment of the message (see its
README.md). Every file is loaded in-process; a representative subset also goes through
the command line (exit 2, one line on stderr, nothing on stdout, no file written).
Defects that are not UTF-8 text are written here into ``tmp_path``. The limits of
:mod:`mascot.design.loader` are checked against docs/design-format.md, and hypothesis fuzzes
the loader and the expression parser: the only exception is DesignError.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot.design import loader
from mascot.kernel.errors import DesignError
from mascot.design.loader import load_design, loads_design
from mascot.design.expressions import parse_expression

from _documents import key_paths
from _paths import DATA, ROOT

BAD = DATA / "bad"
CORPUS = sorted(BAD.glob("*.toml"))
PAPER = (ROOT / "examples" / "jin2023_uav.toml").read_text(encoding="utf-8")
#: The valid scalar design most defects are made from: graph_asymmetric.toml with its defect undone.
SCALAR = (BAD / "graph_asymmetric.toml").read_text(encoding="utf-8").replace(
    "adjacency = [[0, 1, 0], [0, 0, 1], [0, 1, 0]]", "adjacency = [[0, 1, 0], [1, 0, 1], [0, 1, 0]]")


def expectation(path: Path) -> tuple[str | None, str]:
    """(key or None, message fragment) from the file's ``# expect: KEY: FRAGMENT`` line."""
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name}: first line must be '# expect: KEY: FRAGMENT'"
    key, fragment = first[len("# expect: "):].split(": ", 1)
    return (None if key == "-" else key), fragment


def assert_one_clean_line(err: DesignError) -> None:
    """The error prints as one line of printable characters."""
    text = str(err)
    assert "\n" not in text and "\r" not in text, text
    assert text.isprintable(), repr(text)
    assert err.message.strip() == err.message and err.message, repr(text)


# -- the corpus, in process ----------------------------------------------------------------

def test_corpus_is_complete_and_documented():
    assert len(CORPUS) >= 150
    families = {p.name.split("_", 1)[0] for p in CORPUS}
    assert families == {"graph", "length", "value", "sign", "subsystems", "keys", "model", "expr", "file", "limit"}
    readme = (BAD / "README.md").read_text(encoding="utf-8")
    assert all(f"`{family}_`" in readme for family in families)
    for path in CORPUS:
        key, fragment = expectation(path)
        assert fragment, path.name
        assert path.read_text(encoding="utf-8").splitlines()[1].startswith("# defect: "), path.name


def test_corpus_bases_are_valid():
    """The three designs the defects are made from load (so each file has one defect only)."""
    assert loads_design(SCALAR).name == "bad-scalar"
    quad = (BAD / "model_dim_mismatch.toml").read_text(encoding="utf-8")
    assert loads_design(quad.replace("dim = 2", "dim = 3").replace("inputs = 2", "inputs = 3")).name == "bad-quadrotor"
    chain = (BAD / "sign_inputs_below_dim.toml").read_text(encoding="utf-8")
    assert loads_design(chain.replace("inputs = 1", "inputs = 3")).name == "bad-chain"


@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_corpus_file_is_refused_with_its_key_and_message(path):
    key, fragment = expectation(path)
    with pytest.raises(DesignError) as info:
        load_design(path)
    err = info.value
    assert err.key == key, str(err)
    assert fragment in err.message, str(err)
    assert err.source == str(path)
    assert str(err).startswith(f"{path}: " + (f"{key}: " if key else ""))
    assert_one_clean_line(err)


# -- what cannot be stored as a commented UTF-8 text ------------------------------------------

RAW = {
    "empty.toml": (b"", "empty design"),
    "blank.toml": (b"\n \t\n", "empty design"),
    "latin1.toml": ('name = "caf\xe9"\n'.encode("latin-1"), "not UTF-8 text (byte 0xe9 at offset 11)"),
    "utf16.toml": ('name = "x"\n'.encode("utf-16"), "not UTF-8 text"),
    "truncated_utf8.toml": ('name = "λ"\n'.encode()[:9], "not UTF-8 text"),
    "bom.toml": (b"\xef\xbb\xbf" + SCALAR.encode(), "byte-order mark"),
    "nul.toml": (b'name = "a\x00b"\n', "not valid TOML"),
    "binary.png": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "not UTF-8 text"),
    "escape.toml": (b'name = "x"\n\x1b[2J = 1\n', "not valid TOML"),
}


@pytest.mark.parametrize("name", sorted(RAW))
def test_bytes_that_are_not_a_design(tmp_path, name):
    content, fragment = RAW[name]
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert fragment in info.value.message and info.value.key is None, str(info.value)
    assert_one_clean_line(info.value)


def test_missing_files_directories_and_devices(tmp_path):
    cases = [(tmp_path / "missing.toml", "no such file"), (tmp_path, "is a directory"),
             (tmp_path / ("x" * 5000), "cannot open")]
    if Path("/dev/zero").exists():  # a device would never end: only regular files are read
        cases.append((Path("/dev/zero"), "is a character device"))
    for path, fragment in cases:
        with pytest.raises(DesignError) as info:
            load_design(path)
        assert fragment in info.value.message, str(info.value)
        assert_one_clean_line(info.value)


def test_file_larger_than_the_limit(tmp_path):
    path = tmp_path / "big.toml"
    path.write_bytes(b"#" * (loader.MAX_FILE_BYTES + 1))
    with pytest.raises(DesignError, match=f"more than the limit of {loader.MAX_FILE_BYTES}"):
        load_design(path)


def test_a_file_name_with_control_characters_is_printed_escaped(tmp_path):
    path = tmp_path / "a\nb\x1b.toml"
    path.write_text("name = [\n")
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert_one_clean_line(info.value)
    assert "a\\nb\\x1b.toml: not valid TOML" in str(info.value)


# -- limits ----------------------------------------------------------------------------------

LIMITS = {"MAX_FILE_BYTES": 5_000_000, "MAX_AGENTS": 1_000, "MAX_ORDER": 50, "MAX_DIM": 100,
          "MAX_OBSERVER_ORDER": 10, "MAX_RULES": 1_000, "MAX_STATE": 100_000, "MAX_STEPS": 100_000_000}


def test_limits_are_the_documented_ones():
    docs = (ROOT / "docs" / "design-format.md").read_text(encoding="utf-8")
    section = docs[docs.index("## Limits"):]
    for name, value in LIMITS.items():
        assert getattr(loader, name) == value and name in loader.__all__
        assert f"`{name}`" in section and f"{value:,}" in section, name


LIMIT_FILES = {"MAX_AGENTS": "limit_agents", "MAX_ORDER": "limit_order", "MAX_DIM": "limit_dim",
               "MAX_OBSERVER_ORDER": "limit_observer_order", "MAX_RULES": "limit_rules",
               "MAX_STATE": "limit_state_network"}


@pytest.mark.parametrize("name", sorted(LIMIT_FILES))
def test_every_limit_has_a_corpus_file_quoting_it(name):
    """Each limit is exceeded by one in a corpus file whose expected message quotes it
    (MAX_FILE_BYTES: test_file_larger_than_the_limit)."""
    value = getattr(loader, name)
    quoted = str(value)
    fragment = expectation(BAD / f"{LIMIT_FILES[name]}.toml")[1]
    assert f"at most {quoted} " in fragment + " " or fragment.endswith(f"limit of {quoted}"), fragment


def test_limits_themselves_are_allowed():
    """r = MAX_OBSERVER_ORDER and ι = MAX_RULES are accepted: the limits are inclusive."""
    r = loader.MAX_OBSERVER_ORDER
    text = SCALAR.replace("order = 1\nsubsystems = [2]", f"order = {r}\nsubsystems = [2]")
    text = text.replace("gains = [[10]]", f"gains = [{[10] * r}]")
    text = text.replace("count = 3", f"count = {loader.MAX_RULES}")
    d = loads_design(text)
    assert d.agents[0].observer.order == r and d.agents[0].network.rules == loader.MAX_RULES


# -- through the command line --------------------------------------------------------------

CLI_FILES = ["graph_unpinned_component", "length_initial_state", "value_k_nan", "subsystems_observer_repeated",
             "keys_control_character", "model_unknown", "expr_call_import", "limit_order_huge"]
SIMULATE_FILES = ["graph_asymmetric", "expr_lambda"]
REPORT_FILE = "value_initial_state_inf"


@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_cli_main_in_process_refuses_corpus_file(capsys, path):
    """Every corpus file through the command line's own entry point (in this interpreter)."""
    from mascot.cli import main

    with pytest.raises(SystemExit) as info:
        main(["check", str(path)])
    out, err = capsys.readouterr()
    key, fragment = expectation(path)
    assert info.value.code == 2 and out == "", (info.value.code, out)
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: " + (f"{key}: " if key else "")), err
    assert fragment in err and err[:-1].isprintable(), err


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MASCOT_DEBUG"}
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120, env=env)


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory):
    """Run every command-line case at once (each is a fresh interpreter); name -> (args, result, cwd)."""
    base = tmp_path_factory.mktemp("cli")
    raw = base / "raw"
    raw.mkdir()
    (raw / "empty.toml").write_bytes(b"")
    jobs: dict[str, tuple[list[str], Path]] = {}
    for name in CLI_FILES:
        jobs[f"check:{name}"] = (["check", str(BAD / f"{name}.toml")], base / f"check-{name}")
    for name in SIMULATE_FILES:
        cwd = base / f"simulate-{name}"
        jobs[f"simulate:{name}"] = (["simulate", str(BAD / f"{name}.toml"), "--out", str(cwd / "out")], cwd)
    cwd = base / "report"
    jobs["report"] = (["report", str(BAD / f"{REPORT_FILE}.toml"), "-o", str(cwd / "X.pdf")], cwd)
    jobs["check:empty"] = (["check", str(raw / "empty.toml")], base / "check-empty")
    for _, cwd in jobs.values():
        cwd.mkdir()
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {label: pool.submit(_run, args, cwd) for label, (args, cwd) in jobs.items()}
        return {label: (jobs[label][0], futures[label].result(), jobs[label][1]) for label in jobs}


def _assert_refused(run: tuple, key: str | None, fragment: str, *, blank_lines_ok: bool = False) -> None:
    args, p, cwd = run
    assert p.returncode == 2, (args, p.returncode, p.stderr)
    assert p.stdout == "", p.stdout
    assert "Traceback" not in p.stderr
    lines = [line for line in p.stderr.splitlines() if line or not blank_lines_ok]
    assert len(lines) == 1 and p.stderr.endswith("\n"), p.stderr
    line = lines[0]
    assert line.startswith(f"error: {args[1]}: "), line
    assert line.isprintable(), repr(line)
    if key:
        assert f": {key}: " in line, line
    assert fragment in line, line
    assert list(cwd.iterdir()) == [], f"{args[0]} wrote {list(cwd.iterdir())}"


@pytest.mark.slow
@pytest.mark.parametrize("name", CLI_FILES)
def test_cli_check_refuses_corpus_file(cli_runs, name):
    _assert_refused(cli_runs[f"check:{name}"], *expectation(BAD / f"{name}.toml"))


def test_cli_check_refuses_an_empty_file(cli_runs):
    """(Not UTF-8, not TOML, missing files and directories: tests/cli/test_check.py.)"""
    _assert_refused(cli_runs["check:empty"], None, "empty design")


@pytest.mark.parametrize("name", SIMULATE_FILES)
def test_cli_simulate_refuses_and_creates_no_output_directory(cli_runs, name):
    run = cli_runs[f"simulate:{name}"]
    _assert_refused(run, *expectation(BAD / f"{name}.toml"))
    assert not (run[2] / "out").exists() and not (run[2] / "mascot-out").exists()


def test_cli_report_refuses_and_writes_no_pdf(cli_runs):
    run = cli_runs["report"]
    _assert_refused(run, *expectation(BAD / f"{REPORT_FILE}.toml"), blank_lines_ok=True)
    assert not (run[2] / "X.pdf").exists()


def test_cli_report_error_is_the_only_line(cli_runs):
    assert cli_runs["report"][1].stderr.count("\n") == 1


# -- fuzzing ---------------------------------------------------------------------------------

def _loads(text: str) -> None:
    """The fuzz contract: a Design, or a DesignError printed as one clean line."""
    try:
        loads_design(text, source="fuzz.toml")
    except DesignError as err:
        assert_one_clean_line(err)


HOSTILE_TEXT = st.sampled_from([
    "sin(t)", "x2[0]", "x2[9]", "x9[0]", "__class__", "t.__class__", "lambda: 0", "[t for t in t]", "1e400",
    "10**400", "2**2**2**2**2", "x2[0]**1000", "exp(1000)", "1/0", "sqrt(-1)", "eval('1')", "open('f')",
    "(" * 100, "-" * 100 + "t", "+".join(["t"] * 900), "t\x00", "t\x1b[2J", "\u202et", "²", "٢", "", " ",
])
JUNK = st.one_of(
    st.booleans(),
    st.integers(-10**6, 10**6),
    st.sampled_from([0, -1, 10**400, -10**30, 2**63, 10**9, 10**12]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-320, 1e308, -1e308]),
    st.text(max_size=20),
    HOSTILE_TEXT,
    st.lists(st.one_of(st.floats(allow_nan=True), HOSTILE_TEXT), max_size=5),
    st.lists(st.lists(st.integers(-3, 3), max_size=4), max_size=4),
    st.dictionaries(st.sampled_from(["1", "2", "3", "0", "x", "²", " 2", "2\n", "\x1b"]),
                    st.one_of(st.floats(-5, 5), st.lists(st.floats(-5, 5), max_size=3), HOSTILE_TEXT), max_size=3),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
)
KEYS = st.one_of(st.sampled_from(["systm", "k", "C", "gains", "order", "count", "agents", "__init__", "x1", "t"]),
                 st.text(max_size=8))


BASE_DOCS = [tomllib.loads(SCALAR), tomllib.loads(PAPER)]
DOC_PATHS = [[p for p in key_paths(doc) if p] for doc in BASE_DOCS]


def _mutate(doc, path, op, value, key):
    node = doc
    for p in path[:-1]:
        node = node[p]
    last = path[-1]
    if op == "set":
        node[last] = value
    elif op == "delete":
        del node[last]
    elif op == "add_key" and isinstance(node[last], dict):
        node[last][key] = value
    elif op == "duplicate" and isinstance(node[last], list) and node[last]:
        node[last].append(copy.deepcopy(node[last][-1]))
    elif op == "truncate" and isinstance(node[last], list):
        node[last].pop() if node[last] else None


MUTATIONS = st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(["set", "set", "delete", "add_key", "duplicate",
                                                                        "truncate"]), JUNK, KEYS),
                     min_size=1, max_size=3)


@pytest.mark.slow
@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 1), MUTATIONS)
def test_fuzz_mutated_documents_through_toml(which, mutations):
    doc = copy.deepcopy(BASE_DOCS[which])
    paths = DOC_PATHS[which]
    for index, op, value, key in mutations:
        try:
            _mutate(doc, paths[index % len(paths)], op, value, key)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced the parent
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return  # not representable in TOML (e.g. a huge integer)
    _loads(text)


@pytest.mark.slow
@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(0, 1), st.sampled_from(["delete", "insert", "replace"]),
                          st.sampled_from(list("[]{}=,.\"'#\n 0123456789-+eEnaifx_") + ["nan", "inf", "\x00", "é",
                                                                                        "\ufeff", "[[agents]]\n"])),
                min_size=1, max_size=4))
def test_fuzz_character_mutations_of_the_paper_text(edits):
    text = PAPER
    for where, op, piece in edits:
        i = int(where * len(text))
        if op == "delete":
            text = text[:i] + text[i + 1:]
        elif op == "insert":
            text = text[:i] + piece + text[i:]
        else:
            text = text[:i] + piece + text[i + 1:]
    _loads(text)


TOML_VALUES = st.one_of(
    st.sampled_from(["1", "0", "-1", "2.5", "nan", "inf", "-inf", "1e400", "1" + "0" * 30, "true", '"x"', "[]", "{}",
                     "[1, 2]", "[[0, 1], [1, 0]]", '["sin(t)"]', '["x2[0]**99"]', "{ low = 0, high = 1, count = 3 }",
                     '{ 2 = ["x2[0]"] }', '"expressions"', '"quadrotor_attitude"', "[[1], 2]", "[" * 50 + "]" * 50]),
    HOSTILE_TEXT.map(lambda s: json.dumps(s)),
)
TOML_KEYS = st.sampled_from(["name", "format", "agents", "order", "dim", "inputs", "model", "parameters", "F", "G",
                             "adjacency", "pinning", "output", "k", "C", "filter_time_constants", "g_bounds",
                             "subsystems", "gains", "centers", "width", "learning_gain", "leakage", "Q", "a", "b",
                             "pi", "initial_state", "uncertainty", "t_final", "step", "1", "2", "zz", '"a.b"'])
TOML_HEADERS = st.sampled_from(["[system]", "[graph]", "[leader]", "[controller]", "[observer]", "[network]",
                                "[analysis]", "[analysis.bounds]", "[claims]", "[[agents]]", "[simulation]",
                                "[system.F]", "[system.G]", "[agents]", "[[system]]", "[x]"])
TOML_LINES = st.one_of(TOML_HEADERS, st.tuples(TOML_KEYS, TOML_VALUES).map(lambda kv: f"{kv[0]} = {kv[1]}"))


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(TOML_LINES, max_size=30))
def test_fuzz_tomlish_text(lines):
    _loads('name = "fuzz"\n' + "\n".join(lines) + "\n")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["leader", "F", "uncertainty", "disturbance"]), st.one_of(st.text(max_size=40), HOSTILE_TEXT))
def test_fuzz_expressions_inside_a_design(where, text):
    quoted = json.dumps(text, ensure_ascii=False)
    old, new = {
        "leader": ('output = ["0.5*sin(t)"]', f"output = [{quoted}]"),
        "F": ('2 = ["-x1[0] - x2[0]"]', f"2 = [{quoted}]"),
        "uncertainty": ('uncertainty = { 2 = ["0.1*x2[0]"] }', f"uncertainty = {{ 2 = [{quoted}] }}"),
        "disturbance": ('disturbance = { 2 = ["0.2*sin(t)"] }', f"disturbance = {{ 2 = [{quoted}] }}"),
    }[where]
    assert old in SCALAR
    _loads(SCALAR.replace(old, new, 1))


NUMBERS = st.sampled_from(["0", "1", "2", "64", "65", "1e15", "1e16", "1e400", "0.5", "1e-320", "10" * 20, "c"])
UNARY = st.sampled_from(["exp", "log", "sqrt", "tan", "acos", "floor", "sinh", "-", "+", "abs"])
BINARY = st.sampled_from(["+", "-", "*", "/", "**"])


def _numeric(inner):
    return st.one_of(
        st.tuples(UNARY, inner).map(lambda p: f"{p[0]}({p[1]})"),
        st.tuples(inner, BINARY, inner).map(lambda p: f"({p[0]}){p[1]}({p[2]})"),
        st.tuples(st.sampled_from(["atan2", "min", "max"]), inner, inner).map(lambda p: f"{p[0]}({p[1]}, {p[2]})"),
    )


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(st.recursive(st.one_of(NUMBERS, st.sampled_from(["t", "x1[0]"])), _numeric, max_leaves=12))
def test_fuzz_constant_arithmetic(text):
    """Towers of powers, overflowing functions, divisions by constant zero: a DesignError
    or an expression whose constant parts are finite."""
    try:
        expr = parse_expression(text, scalars={"t": casadi.SX.sym("t"), "c": 3.0},
                                vectors={"x1": casadi.SX.sym("x1", 2)}, key="fuzz")
    except DesignError as err:
        assert err.key == "fuzz"
        assert_one_clean_line(err)
        return
    assert isinstance(expr, casadi.SX) and expr.shape == (1, 1)
    if expr.is_constant():
        assert abs(float(expr)) < float("inf")
