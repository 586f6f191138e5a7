"""On-disk caches: derived arrays (nominal control, prior model), content-keyed and written
atomically, and the guard that keeps numba's cache of msev's compiled kernels fresh."""

from __future__ import annotations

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

STAMP_NAME = "msev-kernels.stamp"
"""File beside numba's cache files that records the :func:`code_fingerprint` they were built from."""

_checked: set = set()


#: The subpackages of msev that define compiled kernels, each with the subpackages whose kernels
#: its own call (and numba inlines): a plant kernel depends on the plant's sources only, a
#: trajectory kernel on the trajectory's, a nominal kernel (the objective of eq. (31) calls
#: ``plant.integrate.step`` and ``trajectory.path.z_nom_eval``) on all three.
KERNEL_PACKAGES = {
    "plant": (),
    "trajectory": (),
    "nominal": ("plant", "trajectory"),
    "controllers": ("innovations.py",),
    "estimation.py": (),  # top-level modules with kernels of their own only
    "innovations.py": (),
    # the loop of Fig. 1 compiled: it calls the plant's, the laws' and the estimator's kernels
    "compiled_loop.py": ("plant", "controllers", "estimation.py", "innovations.py"),
}


def compiled_sources(packages=None) -> list[Path]:
    """The source files of msev's compiled kernels and of the code they inline: every ``*.py`` of
    the packages of :data:`KERNEL_PACKAGES` (or only of ``packages``), package by package, and
    the top-level modules it lists."""
    root = Path(__file__).resolve().parent
    names = KERNEL_PACKAGES if packages is None else packages
    return [f for name in names
            for f in ([root / name] if name.endswith(".py") else sorted((root / name).glob("*.py")))]  # fmt: skip


def kernel_sources(kernel) -> list[Path]:
    """The :func:`compiled_sources` whose code ``kernel`` can inline: those of its own package and
    of the packages it calls (:data:`KERNEL_PACKAGES`).

    Raises
    ------
    ValueError
        The kernel is defined outside the packages of :data:`KERNEL_PACKAGES`: list its package
        there, with the packages it calls, so that the guard covers it.
    """
    source = Path(kernel.py_func.__code__.co_filename).resolve()
    top = source.parent == Path(__file__).resolve().parent
    home = source.name if top else source.parent.name
    if home not in KERNEL_PACKAGES:
        raise ValueError(
            f"compiled kernel {kernel.py_func.__qualname__!r} is in msev_cli/{home}, which "
            f"msev_cli.cache.KERNEL_PACKAGES does not list"
        )
    return package_sources(home)


def package_sources(home) -> list[Path]:
    """The :func:`compiled_sources` that the kernels of ``home`` (a key of
    :data:`KERNEL_PACKAGES`) can inline: its own and those of the packages it calls."""
    return compiled_sources((home, *KERNEL_PACKAGES[home]))


def code_fingerprint(files=None) -> str:
    """SHA-256 of the names and contents of ``files`` (default :func:`compiled_sources`)."""
    h = hashlib.sha256()
    for f in compiled_sources() if files is None else files:
        h.update(Path(f).name.encode())
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def drop_stale_kernels(kernel) -> bool:
    """Delete numba's cached kernels beside ``kernel`` if msev's compiled sources have changed.

    numba keys a cached function on its own source file only: a kernel that inlines a function
    from another file (``integrate.step`` calls ``aerosonde.forces_moments``), or a constant of
    ``params.py``, is loaded from disk unchanged after that file is edited. A stamp file
    (:data:`STAMP_NAME`) in the cache directory of ``kernel`` records the
    :func:`code_fingerprint` of :func:`kernel_sources` the files there were built from. When it
    differs, every cached kernel of those modules in that directory is deleted, so that numba
    compiles them again, and the stamp is rewritten. Other files in the directory are left
    alone; an edit of ``nominal/*.py`` leaves the plant's cache in place, an edit of
    ``plant/*.py`` drops the nominal kernels too.

    Call it at the end of each module that defines kernels, before any of them runs; the work is
    done once per process and directory. Returns whether files were deleted.
    """
    try:
        cache_dir = Path(kernel.stats.cache_path)
    except (AttributeError, TypeError):  # pragma: no cover - numba caching unavailable
        return False
    if cache_dir in _checked:
        return False
    _checked.add(cache_dir)
    sources = kernel_sources(kernel)
    fingerprint = code_fingerprint(sources)
    stamp = cache_dir / STAMP_NAME
    try:
        if stamp.read_text() == fingerprint:
            return False
    except OSError:
        pass
    modules = {p.stem for p in sources}
    dropped = False
    for path in cache_dir.glob("*.nb[ic]"):
        if path.name.split(".", 1)[0] in modules:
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
