"""The on-disk cache of nominal solutions: content-keyed ``.npz`` files, written atomically.

:func:`load_or_compute` stores results under ``cache_dir`` as ``nominal-<key>.npz``, keyed by
:func:`search_key` of what the plant kind says its solution depends on, and writes them atomically
(a temporary file in the same directory, then :func:`os.replace`), so parallel jobs computing the
same key are safe. The plant kinds key their solutions: the aircraft's
:func:`msev_cli.plant.aircraft.nominal.cache_key`, JSBSim's :mod:`msev_cli.plant.jsbsim.nominal`.

Both trust their arguments: the ``nominal`` section as :func:`msev_cli.nominal.settings.validate`
returns it, and ``T`` (float > 0), ``samples`` and ``horizon`` (ints >= 1) as the run schema
(:func:`msev_cli.schema.validate`) leaves them. For plain arguments use
:func:`msev_cli.plant.aircraft.nominal.compute_nominal`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..cache import atomic_savez, content_key, load_npz
from .result import NominalResult

__all__ = [
    "CACHE_FORMAT",
    "OPTIMISER_KEYS",
    "cache_path",
    "load_or_compute",
    "plain",
    "search_key",
]

#: Version of the cache file layout and of the algorithm; bump it to invalidate every cached nominal.
CACHE_FORMAT = 1

#: Keys of the nominal section that change the computed arrays (and so enter the cache key).
OPTIMISER_KEYS = (
    "method",
    "bounds",
    "xatol",
    "fatol",
    "maxiter",
    "window",
    "simplex_step",
    "snap",
    "n_sub",
)


def plain(obj):
    """A JSON-able copy: mappings with string keys, lists, floats/ints/str/bool/None."""
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return repr(float(obj))
    if obj is None or isinstance(obj, str):
        return obj
    return repr(obj)


def search_key(plant, trajectory, T, samples, horizon, nominal, **extra):
    """The content key of a nominal search on any plant: :data:`CACHE_FORMAT`, the plant's
    identity ``plant``, the trajectory, T, N, K, the optimiser settings of the ``nominal``
    section, and the ``extra`` entries (the code's fingerprint, the plant kind)."""
    payload = {
        "format": CACHE_FORMAT,
        "plant": plant,
        "trajectory": plain(trajectory.config),
        "T": repr(T),
        "horizon": horizon,
        "samples": samples,
        "optimiser": plain({k: nominal[k] for k in OPTIMISER_KEYS}),
        **extra,
    }
    return content_key(payload)


def cache_path(cache_dir, key):
    """The cache file for ``key`` under ``cache_dir``."""
    return Path(cache_dir) / f"nominal-{key}.npz"


def save_result(path, result, key):
    """Write ``result`` to ``path`` atomically: a temporary file in the same directory, then
    :func:`os.replace`. Concurrent writers of the same key each replace the file whole."""
    meta = {
        "key": key,
        "format": CACHE_FORMAT,
        "horizon": result.horizon,
        "method": result.method,
        "bounds": list(result.bounds),
        "T": result.T,
        "status": result.status,
        "warnings": [w for w in result.warnings if not w.startswith("infeasible trajectory")],
        "failure": result.failure,
        "failure_step": result.failure_step,
    }
    atomic_savez(
        path,
        x=result.x,
        u=result.u,
        z_desired=result.z_desired,
        deflection=result.deflection,
        evaluations=result.evaluations,
        domain_limited=result.domain_limited,
        meta=np.array(json.dumps(meta)),
    )


def load_result(path, key=None):
    """Read a cached result; ``None`` if it is missing, unreadable or for another key."""
    data = load_npz(path)
    if data is None:
        return None
    try:
        meta = json.loads(str(data["meta"]))
        if meta.get("format") != CACHE_FORMAT or (key is not None and meta.get("key") != key):
            return None
        status = meta["status"] if meta["status"] == "failed" else "ok"
        return NominalResult(
            x=data["x"],
            u=data["u"],
            z_desired=data["z_desired"],
            deflection=data["deflection"],
            evaluations=data["evaluations"],
            domain_limited=data["domain_limited"],
            horizon=int(meta["horizon"]),
            method=meta["method"],
            bounds=tuple(meta["bounds"]),
            T=float(meta["T"]),
            status=status,
            warnings=list(meta["warnings"]),
            failure=meta["failure"],
            failure_step=meta["failure_step"],
        )
    except (ValueError, KeyError, TypeError, json.JSONDecodeError):
        return None


def load_or_compute(key, compute, cache_dir):
    """The nominal solution stored under ``key`` in ``cache_dir``, or ``compute()`` stored there
    (atomically); ``(result, cache_hit)``. The infeasibility rule is the caller's to apply. A
    plant kind with its own prediction (JSBSim's) keys its own solutions and shares this store."""
    path = cache_path(cache_dir, key)
    result = load_result(path, key) if path.exists() else None
    hit = result is not None
    if not hit:
        result = compute()
        save_result(path, result, key)
    return result, hit
