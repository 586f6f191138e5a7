"""No import cycle in msev: the static import graph is acyclic, and every module imports in a fresh
interpreter whatever the order."""

import ast
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "msev_cli"


def _modules():
    """msev module name -> source file, for every .py file of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("msev_cli", *path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name, path, modules):
    """The msev modules that ``name`` imports, anywhere in its source (inside functions too:
    an import there is a dependency all the same)."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                       for a in node.names]  # fmt: skip
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def _graph():
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_the_static_import_graph_has_no_cycle():
    graph = _graph()
    assert {"msev_cli.schema", "msev_cli.plant.armax.loop", "msev_cli.validators"} <= set(graph)
    assert "msev_cli.validators" in graph["msev_cli.plant.armax.loop"]  # the graph sees imports
    assert _cycles(graph) == []


def test_the_small_validators_are_a_leaf():
    graph = _graph()
    assert graph["msev_cli.errors"] == set()
    assert graph["msev_cli.validators"] == {"msev_cli.errors"}


ORDERS = ["sorted", "reversed", 1, 2, 3]


@pytest.mark.parametrize("order", ORDERS)
def test_every_module_imports_in_a_fresh_interpreter_in_any_order(order):
    names = sorted(n for n in _modules() if not n.endswith("__main__"))  # __main__ runs msev
    if order == "reversed":
        names.reverse()
    elif order != "sorted":
        random.Random(order).shuffle(names)
    code = "import importlib, sys\nfor name in sys.argv[1:]:\n    importlib.import_module(name)\n"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", code, *names], capture_output=True, text=True,
                          env=env, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
