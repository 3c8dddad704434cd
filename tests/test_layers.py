"""The source tree is the import tree: every import points down the layer order, no circles.

Layers, bottom to top (README, "Layout"; pyproject's package-dir):
kernel <- design <- symbolic <- verify <- codegen <- simulate <- deploy <- sweep <- reports <- mascot (the CLI).
Every import of every module is parsed (module level and inside functions, relative
ones resolved), so a lazy import cannot hide an upward arrow. Within a layer,
modules may import each other but not in a circle.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ["kernel", "design", "symbolic", "verify", "codegen", "simulate", "deploy", "sweep", "reports", "mascot"]


def test_the_result_cache_fingerprints_every_layer():
    """kernel/result_cache.py hashes the sources of the layers it lists: every layer of this order."""
    from mascot.kernel.result_cache import LAYERS as FINGERPRINTED

    assert list(FINGERPRINTED) == LAYERS


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts if parts[0] == "mascot" else ["mascot", *parts])


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "mascot":
        return None
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS[:-1] else "mascot"


def imports_of(source: str, module: str, is_package: bool) -> list[tuple[int, str, tuple[str, ...]]]:
    """(line, absolute module, imported names) of every project import in ``source``."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, ()) for a in node.names if a.name.split(".")[0] == "mascot"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "mascot":
                out.append((node.lineno, target, tuple(a.name for a in node.names)))
    return out


def _sources() -> dict[str, tuple[Path, str]]:
    files = {}
    for layer in LAYERS:
        for path in sorted((ROOT / layer).rglob("*.py")):
            files[_module_name(path)] = (path, path.read_text(encoding="utf-8"))
    return files


def violations(files: dict[str, tuple[Path, str]]) -> list[str]:
    """Upward imports and circles among ``files`` (module name -> (path, source)), as printable lines."""
    rank = {name: i for i, name in enumerate(LAYERS)}
    bad, graph = [], {}
    for module, (path, text) in files.items():
        here = _layer(module)
        edges = set()
        for line, target, names in imports_of(text, module, path.name == "__init__.py"):
            there = _layer(target)
            if there is not None and rank[there] > rank[here]:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {here} imports {target} ({there} is above {here})")
            # the imported module; for "from package import module", that module
            subs = {f"{target}.{n}" for n in names if f"{target}.{n}" in files}
            edges |= subs or {target if target in files else target.rsplit(".", 1)[0]}
        graph[module] = {e for e in edges if e in files and e != module}
    # circles between modules (Tarjan's strongly connected components), package faces excluded:
    # a package's __init__ re-exports lazily and imports nothing of its modules at import time
    faces = {m for m, (p, _) in files.items() if p.name == "__init__.py"}
    index, low, stack, on, count = {}, {}, [], set(), [0]

    def visit(v: str) -> None:
        index[v] = low[v] = count[0]
        count[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w in faces:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                bad.append("circle: " + " -> ".join(sorted(comp)))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index and v not in faces:
            visit(v)
    return bad


def test_every_import_points_down_and_there_is_no_circle():
    bad = violations(_sources())
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


@pytest.mark.slow
def test_a_planted_upward_import_and_a_planted_circle_are_caught():
    """The checker can fail: a function-level import of the CLI from symbolic/, and a two-module circle."""
    files = _sources()
    path, text = files["mascot.symbolic.laws"]
    files["mascot.symbolic.laws"] = (path, text + "\n\ndef _planted():\n    from mascot.cli import app\n")
    bad = violations(files)
    assert any("symbolic/laws.py" in b and "mascot.cli" in b for b in bad), bad
    files = _sources()
    path_a, text_a = files["mascot.verify.lemma4"]
    path_b, text_b = files["mascot.verify.theorem1"]
    files["mascot.verify.lemma4"] = (path_a, text_a + "\nfrom . import theorem1\n")
    files["mascot.verify.theorem1"] = (path_b, text_b + "\nfrom .lemma4 import laplacian\n")
    bad = violations(files)
    assert any(b.startswith("circle:") and "mascot.verify.lemma4" in b and "mascot.verify.theorem1" in b
               for b in bad), bad


def private_imports(files: dict[str, tuple[Path, str]]) -> list[str]:
    """``from M import _name`` of another module's private name (one leading underscore), as printable lines."""
    bad = []
    for module, (path, text) in files.items():
        for line, target, names in imports_of(text, module, path.name == "__init__.py"):
            for name in names:
                if name.startswith("_") and not name.startswith("__"):
                    bad.append(f"{path.relative_to(ROOT)}:{line}: imports {target}.{name}, a private name")
    return bad


def test_no_module_imports_a_private_name_of_another():
    bad = private_imports(_sources())
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_a_planted_private_import_is_caught():
    files = _sources()
    path, text = files["mascot.simulate.refute"]
    files["mascot.simulate.refute"] = (path, text + "\n\ndef _planted():\n    from mascot.verify.region import _leader_bound\n")
    assert any("refute.py" in b and "_leader_bound" in b for b in private_imports(files))


def test_top_level_source_folders_are_exactly_the_layers():
    found = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert found == set(LAYERS)


@pytest.mark.subprocess
@pytest.mark.parametrize("statement", ["import mascot.symbolic.laws", "import mascot.cli"])
def test_light_imports_load_no_pydantic_and_no_loader(statement):
    """Measured like ``python -X importtime``: the modules loaded by one import, in a fresh interpreter."""
    code = f"import sys; {statement}; print(sorted(m for m in sys.modules if m.startswith(('pydantic', 'mascot.design.loader', 'mascot.design.schema'))))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert r.stdout.strip() == "[]", r.stdout
