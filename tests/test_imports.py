"""No import cycle in msev: the static import graph is acyclic, and every module imports in a fresh
interpreter whatever the order. The parts of msev keep the layers of docs/architecture.md, and a
library with one home (jsbsim, h5py) is imported only there."""

import ast
import os
import random
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "msev_cli"
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def _modules():
    """msev module name -> source file, for every .py file of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("msev_cli", *path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _import_sites(name, path, modules):
    """``(module, line)`` for each msev module that ``name`` imports, anywhere in its source
    (inside functions too: an import there is a dependency all the same). ``from pkg import x``
    counts as ``pkg.x`` where that is a module, else as ``pkg``."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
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
        for t in targets:
            if t in modules and t != name:
                yield t, node.lineno


def _imports(name, path, modules):
    """The msev modules that ``name`` imports, anywhere in its source."""
    return {t for t, _ in _import_sites(name, path, modules)}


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


# --------------------------------------------------------------------------------------------
# The layers of docs/architecture.md


def _part(module):
    """The top-level part of msev module ``module`` (``msev_cli.plant.aircraft.loop`` ->
    ``plant``), or None for the package face ``msev_cli`` itself."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _package_parts():
    """Every part of msev: its top-level modules and subpackages (the face ``__init__`` is none),
    each with its source file or directory, relative to the repository."""
    out = {}
    for path in sorted(PACKAGE.iterdir()):
        if path.suffix == ".py" and path.stem != "__init__":
            out[path.stem] = path.relative_to(ROOT).as_posix()
        elif path.is_dir() and not path.is_symlink() and (path / "__init__.py").is_file():
            out[path.name] = path.relative_to(ROOT).as_posix() + "/"
    return out


def _markdown_table(text, header):
    """The rows (lists of cell texts) of the Markdown table of ``text`` whose header row starts
    with the cells ``header``."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.lstrip().startswith("|") and cells[: len(header)] == list(header):
            rows = []
            for row in lines[i + 2 :]:
                if not row.lstrip().startswith("|"):
                    break
                rows.append([c.strip() for c in row.strip().strip("|").split("|")])
            return rows
    raise AssertionError(f"{ARCHITECTURE.name}: no table with the header {' | '.join(header)}")


def _layer_map(text):
    """Part -> (layer index, layer name), from the table *layer | name | parts* of
    docs/architecture.md: the names in backticks of the column *parts*, lowest layer first."""
    layers = {}
    rows = _markdown_table(text, ("layer", "name", "parts"))
    for index, (number, name, parts, *_) in enumerate(rows):
        assert number == str(index), f"{ARCHITECTURE.name}: layer {number!r} is row {index}"
        for part in re.findall(r"`([^`]+)`", parts):
            twice = layers.get(part, (None, None))[1]
            assert twice is None, f"{ARCHITECTURE.name}: {part} in layers {twice} and {name}"
            layers[part] = (index, name)
    return layers


def _part_edges():
    """``(importer, imported, "file:line")`` for every import of one part of msev by another;
    the package face is the importer or the imported ``None``."""
    modules = _modules()
    edges = []
    for name, path in modules.items():
        for target, line in _import_sites(name, path, modules):
            a, b = _part(name), _part(target)
            if a != b:
                edges.append((a, b, f"{path.relative_to(ROOT).as_posix()}:{line}"))
    return edges


def _rule_breaks(layers, edges):
    """What in ``edges`` breaks the map ``layers`` (part -> (index, name)): an import that goes up
    a layer, or one whose importer or imported part the map does not place. Importing the package
    face (``None``) is allowed from anywhere (Python runs it before any part); the face itself is
    checked apart. One message per import, naming its file and line."""
    out = []
    for a, b, site in edges:
        if a is None or b is None:
            continue
        missing = [p for p in (a, b) if p not in layers]
        if missing:
            out.append(f"{site}: {a} imports {b}, but {ARCHITECTURE.name} places no part "
                       f"{' or '.join(missing)}")  # fmt: skip
        elif layers[b][0] > layers[a][0]:
            (la, na), (lb, nb) = layers[a], layers[b]
            out.append(f"{site}: {a} (layer {la}, {na}) imports {b} (layer {lb}, {nb}): a part "
                       f"may import only parts of its own or of lower layers")  # fmt: skip
    return out


def _part_cycles(edges):
    """The cycles among the parts of ``edges``, each with the sites of the imports inside it."""
    graph, sites = {}, {}
    for a, b, site in edges:
        if a is None or b is None:
            continue
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
        sites.setdefault((a, b), site)
    out = []
    for component in _cycles(graph):
        inside = sorted((a, b) for a in component for b in graph[a] if b in component)
        out.append(f"a cycle among the parts {', '.join(component)}: "
                   + "; ".join(f"{a} -> {b} at {sites[a, b]}" for a, b in inside))  # fmt: skip
    return out


def test_the_map_checker_finds_an_upward_import_an_unplaced_part_and_a_cycle():
    text = """
| layer | name | parts | what |
|---|---|---|---|
| 0 | low | `a` `b` | x |
| 1 | high | `c` | y |
"""
    layers = _layer_map(text)
    assert layers == {"a": (0, "low"), "b": (0, "low"), "c": (1, "high")}
    edges = [("c", "a", "c.py:1"), ("a", "c", "a.py:2"), ("b", "d", "b.py:3"), ("a", None, "a.py:4"),
             ("a", "b", "a.py:5"), ("b", "a", "b.py:6")]  # fmt: skip
    assert _rule_breaks(layers, edges) == [
        "a.py:2: a (layer 0, low) imports c (layer 1, high): a part may import only parts of its "
        "own or of lower layers",
        "b.py:3: b imports d, but architecture.md places no part d",
    ]
    assert _part_cycles(edges) == [
        "a cycle among the parts a, b, c: a -> b at a.py:5; a -> c at a.py:2; b -> a at b.py:6; "
        "c -> a at c.py:1"
    ]
    with pytest.raises(AssertionError, match="in layers low and high"):
        _layer_map(text.replace("`c`", "`a`"))


def test_the_layer_map_places_every_part_of_msev_once():
    layers = _layer_map(ARCHITECTURE.read_text(encoding="utf-8"))
    parts = _package_parts()
    unplaced = [f"{parts[p]} (part {p})" for p in sorted(set(parts) - set(layers))]
    stale = sorted(set(layers) - set(parts))
    assert not unplaced, f"{ARCHITECTURE.name} places no layer for: {', '.join(unplaced)}"
    assert not stale, f"{ARCHITECTURE.name} names parts that msev does not have: {', '.join(stale)}"


def test_no_part_imports_a_part_of_a_higher_layer():
    layers = _layer_map(ARCHITECTURE.read_text(encoding="utf-8"))
    edges = _part_edges()
    assert ("plant", "nominal") in {(a, b) for a, b, _ in edges}  # the graph sees the imports
    breaks = _rule_breaks(layers, edges)
    assert not breaks, "imports against docs/architecture.md:\n" + "\n".join(breaks)


def test_the_parts_import_one_another_without_a_cycle():
    cycles = _part_cycles(_part_edges())
    assert not cycles, "\n".join(cycles)


def test_the_package_face_imports_only_the_base_layer():
    # Python runs msev_cli/__init__.py before any part: what it imports itself must be light
    layers = _layer_map(ARCHITECTURE.read_text(encoding="utf-8"))
    base = {part for part, (index, _) in layers.items() if index == 0}
    heavy = [f"{site}: the package face imports {b}, which is not in the base layer"
             for a, b, site in _part_edges() if a is None and b not in base]  # fmt: skip
    assert not heavy, "\n".join(heavy)


# --------------------------------------------------------------------------------------------
# Libraries with one home


def _library_homes():
    """Library -> the path (relative to the repository) under which alone msev imports it, from
    the table *library | imported only under* of docs/architecture.md."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    rows = _markdown_table(text, ("library", "imported only under"))
    return {row[0].strip("`"): row[1].strip("`") for row in rows}


def _library_importers(library):
    """``file:line`` of every import of ``library`` (or of a submodule) in msev's sources: import
    statements anywhere in a file, and ``import_module``/``__import__`` of a constant name."""

    def named(module):
        return module == library or module.startswith(f"{library}.")

    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                hit = any(named(a.name) for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                hit = node.level == 0 and named(node.module or "")
            elif isinstance(node, ast.Call) and node.args:
                func = node.func
                fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
                arg = node.args[0]
                hit = (fname in ("import_module", "__import__") and isinstance(arg, ast.Constant)
                       and isinstance(arg.value, str) and named(arg.value))  # fmt: skip
            else:
                continue
            if hit:
                out.append(f"{path.relative_to(ROOT).as_posix()}:{node.lineno}")
    return out


def test_jsbsim_has_its_one_home_in_the_map():
    assert _library_homes()["jsbsim"] == "msev_cli/plant/jsbsim/"


@pytest.mark.parametrize("library", sorted(_library_homes()))
def test_a_library_with_one_home_is_imported_only_there(library):
    home = _library_homes()[library]
    sites = _library_importers(library)
    assert sites, f"msev does not import {library} at all"  # the finder sees the imports
    outside = [s for s in sites if not s.startswith(home)]
    assert not outside, f"{library} is imported outside {home}: {', '.join(outside)}"
