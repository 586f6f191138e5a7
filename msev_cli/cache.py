"""On-disk caches: derived arrays (nominal control, prior model), content-keyed and written
atomically, and the guard that keeps numba's cache of msev's compiled kernels fresh."""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np


def content_key(payload) -> str:
    """SHA-256 hex digest of a JSON-able payload (keys sorted)."""
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _atomic_write(path, mode, write):
    """Write with ``write(file)`` to a temporary file beside ``path``, then rename it there."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text) -> Path:
    """Write ``text`` to ``path`` atomically (a temporary file in the same directory, renamed)."""
    return _atomic_write(path, "w", lambda f: f.write(text))


def atomic_savez(path, **arrays) -> Path:
    """``numpy.savez`` to a temporary file in the same directory, then :func:`os.replace`.

    Parallel writers of the same path each replace the file whole; a reader never sees a partial
    file.
    """
    return _atomic_write(path, "wb", lambda f: np.savez(f, **arrays))


def load_npz(path):
    """The arrays of an ``.npz`` file as a dict, or None when it is missing or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k].copy() for k in data.files}
    except (OSError, ValueError, KeyError):
        return None


# --------------------------------------------------------------------------------------------
# numba's cache of the compiled kernels

STAMP_SUFFIX = ".msev-kernels.stamp"
"""Ending of the file beside numba's cache files of a module (``<module>.msev-kernels.stamp``)
that records the :func:`code_fingerprint` they were built from."""

_PACKAGE = Path(__file__).resolve().parent
_checked: set = set()


def _module_file(name):
    """The source file of msev module ``name`` (dotted, ``msev_cli.…``), or None."""
    parts = name.split(".")[1:]
    base = _PACKAGE.joinpath(*parts)
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _module_name(path):
    rel = Path(path).resolve().relative_to(_PACKAGE.parent).with_suffix("").parts
    return ".".join(rel[:-1] if rel[-1] == "__init__" else rel)


def module_imports(path) -> list[str]:
    """The msev modules that the module at ``path`` imports at module level (dotted names).

    Only module-level imports count: compiled code can call (and numba inline) only functions
    and constants bound when the module is loaded, not what a function imports when it runs.
    ``from pkg import name`` counts as ``pkg.name`` where that is a module, else as ``pkg``.
    """
    path = Path(path).resolve()
    name = _module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = []

    def visit(nodes):
        for n in nodes:
            if isinstance(n, (ast.If, ast.Try)):
                visit(n.body)
                visit(getattr(n, "orelse", []))
                for h in getattr(n, "handlers", []):
                    visit(h.body)
            elif isinstance(n, ast.Import):
                out.extend(a.name for a in n.names)
            elif isinstance(n, ast.ImportFrom):
                base = package[: len(package) - n.level + 1] if n.level else []
                mod = ".".join(base + ([n.module] if n.module else []))
                for a in n.names:
                    sub = f"{mod}.{a.name}"
                    out.append(sub if _module_file(sub) else mod)

    visit(ast.parse(path.read_text()).body)
    return sorted({m for m in out if m.split(".")[0] == _PACKAGE.name and _module_file(m)})


def module_sources(path) -> list[Path]:
    """The source files whose code the kernels of the module at ``path`` can inline: the module
    itself and every msev module it imports at module level, transitively
    (:func:`module_imports`), sorted by path."""
    seen, todo = set(), [Path(path).resolve()]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo.extend(_module_file(m) for m in module_imports(f))
    return sorted(seen)


def kernel_sources(kernel) -> list[Path]:
    """:func:`module_sources` of the module that defines the numba dispatcher ``kernel``."""
    return module_sources(kernel.py_func.__code__.co_filename)


def kernel_modules() -> list[str]:
    """The msev modules that define a compiled kernel cached on disk, found in the sources.

    A kernel is a module-level function decorated with a call that passes ``cache=True``
    (``numba.njit(cache=True)``), or with a name bound at module level, anywhere in msev, to
    such a call (``plant_kernel = njit(cache=True, ...)``).
    """
    trees = {f: ast.parse(f.read_text()) for f in sorted(_PACKAGE.rglob("*.py"))}

    def caches(node):
        return any(isinstance(c, ast.Call) and any(k.arg == "cache" and
                   isinstance(k.value, ast.Constant) and k.value.value is True for k in c.keywords)
                   for c in ast.walk(node))  # fmt: skip

    decorators = {t.id for tree in trees.values() for n in tree.body
                  if isinstance(n, ast.Assign) and caches(n.value)
                  for t in n.targets if isinstance(t, ast.Name)}  # fmt: skip

    def is_kernel(n):
        return isinstance(n, ast.FunctionDef) and any(
            caches(d) or (isinstance(d, ast.Name) and d.id in decorators) for d in n.decorator_list
        )

    return [_module_name(f) for f, tree in trees.items() if any(map(is_kernel, tree.body))]


def code_fingerprint(files) -> str:
    """SHA-256 of the names and contents of ``files``."""
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).name.encode())
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def drop_stale_kernels(kernel) -> bool:
    """Delete numba's cached kernels of the module of ``kernel`` if the code they can inline has
    changed since they were built.

    numba keys a cached function on its own source file only: a kernel that inlines a function
    from another file (``integrate.step`` calls ``aerosonde.forces_moments``), or a constant of
    ``params.py``, is loaded from disk unchanged after that file is edited. A stamp file
    (``<module>`` + :data:`STAMP_SUFFIX`) in the cache directory of ``kernel`` records the
    :func:`code_fingerprint` of :func:`kernel_sources` that the module's cache files there were
    built from. When it differs, those cache files are deleted, so that numba compiles the
    module's kernels again, and the stamp is rewritten. Other modules' files are left alone.
    Returns whether files were deleted.
    """
    try:
        cache_dir = Path(kernel.stats.cache_path)
    except (AttributeError, TypeError):  # pragma: no cover - numba caching unavailable
        return False
    source = Path(kernel.py_func.__code__.co_filename).resolve()
    if (cache_dir, source) in _checked:
        return False
    _checked.add((cache_dir, source))
    fingerprint = code_fingerprint(kernel_sources(kernel))
    stamp = cache_dir / f"{source.stem}{STAMP_SUFFIX}"
    try:
        if stamp.read_text() == fingerprint:
            return False
    except OSError:
        pass
    dropped = False
    for path in cache_dir.glob(f"{source.stem}.*.nb[ic]"):
        try:
            path.unlink()
            dropped = True
        except OSError:  # pragma: no cover - removed by a parallel process
            pass
    try:
        atomic_write_text(stamp, fingerprint)
    except OSError:  # pragma: no cover - read-only cache directory
        pass
    return dropped


@functools.cache
def check_kernels() -> list[str]:
    """Keep numba's disk cache of every msev kernel fresh: :func:`drop_stale_kernels` on each
    module of :func:`kernel_modules`; the modules whose cache was dropped.

    The compiled path calls it before a kernel runs: the simulation
    (:func:`msev_cli.simulate.run`) and the aircraft model
    (:meth:`msev_cli.plant.aircraft.model.Aircraft.from_config`, before its trim); the test
    suite at its start. It imports the kernel modules (numba compiles nothing until a kernel is
    called) and does the work once per process: later calls return the first one's answer.
    """
    from importlib import import_module

    from numba.core.registry import CPUDispatcher

    dropped = []
    for name in kernel_modules():
        module = import_module(name)
        kernel = next((v for v in vars(module).values() if isinstance(v, CPUDispatcher)
                       and v.py_func.__module__ == name), None)  # fmt: skip
        if kernel is not None and drop_stale_kernels(kernel):
            dropped.append(name)
    return dropped
