"""The ``nominal`` configuration section of eq. (31): its defaults and its rules.

The section is validated once, by the run schema (through
:func:`msev_cli.plant.aircraft.loop.validate`) or by
:func:`msev_cli.plant.aircraft.nominal.compute_nominal` for plain arguments; the search, the cache key and
the cache trust the dict :func:`validate` returns. This module loads neither numba nor SciPy, so
that validating a configuration (before every job of a sweep) stays cheap.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import ConfigError
from ..validators import as_finite, as_int

__all__ = ["DEFAULTS", "METHODS", "validate", "validate_run"]

#: The optimisers: bounded scalar methods (Brent; a bounded secant) and the paper's Nelder–Mead.
METHODS = ("bounded", "secant", "nelder-mead")

#: Defaults of the ``nominal`` section, see ``conf/nominal/default.yaml``.
DEFAULTS = {
    "method": "bounded",
    "bounds": [-0.25, 0.25],
    "xatol": 1.0e-5,
    "fatol": 1.0e-6,
    "maxiter": 200,
    "window": 0.01,
    "simplex_step": 0.01,
    "snap": 1.0e-3,
    "n_sub": None,
    "infeasible_run": 20,
    "on_infeasible": "warn",
}


def validate(section):
    """Check a ``nominal`` configuration section and return it normalised, defaults filled in.

    Parameters
    ----------
    section : Mapping or None
        Keys of :data:`DEFAULTS`; missing keys take the default.

    Returns
    -------
    dict
        Every key of :data:`DEFAULTS`, with ``bounds`` a list of two floats.

    Raises
    ------
    ConfigError
        For an unknown key or a value that breaks its rule, e.g.
        ``ConfigError("nominal.bounds", [0.2, -0.2], "lower bound must be below upper bound")``.
    """
    section = {} if section is None else section
    if not isinstance(section, Mapping):
        raise ConfigError("nominal", section, "must be a mapping")
    for key in section:
        if key not in DEFAULTS:
            raise ConfigError(f"nominal.{key}", section[key], "unknown key")
    cfg = {**DEFAULTS, **dict(section)}
    if cfg["method"] not in METHODS:
        raise ConfigError("nominal.method", cfg["method"], f"must be one of {list(METHODS)}")
    bounds = cfg["bounds"]
    rule = "must be [lower, upper] in rad, two finite numbers"
    if isinstance(bounds, (str, bytes, Mapping)) or not hasattr(bounds, "__len__"):
        raise ConfigError("nominal.bounds", bounds, rule)
    if len(bounds) != 2:
        raise ConfigError("nominal.bounds", bounds, rule)
    lo, hi = (as_finite("nominal.bounds", b, rule) for b in bounds)
    if not lo < hi:
        raise ConfigError("nominal.bounds", list(bounds), "lower bound must be below upper bound")
    positive = ("xatol", "fatol", "window", "simplex_step", "snap")
    out = {"method": cfg["method"], "bounds": [lo, hi]}
    for key in positive:
        out[key] = as_finite(f"nominal.{key}", cfg[key], "must be a finite number > 0")
        if out[key] <= 0.0:
            raise ConfigError(f"nominal.{key}", cfg[key], "must be a finite number > 0")
    out["maxiter"] = as_int("nominal.maxiter", cfg["maxiter"], 1)
    out["n_sub"] = None if cfg["n_sub"] is None else as_int("nominal.n_sub", cfg["n_sub"], 1)
    out["infeasible_run"] = as_int("nominal.infeasible_run", cfg["infeasible_run"], 1)
    if cfg["on_infeasible"] not in ("warn", "error"):
        raise ConfigError(
            "nominal.on_infeasible", cfg["on_infeasible"], "must be 'warn' or 'error'"
        )
    out["on_infeasible"] = cfg["on_infeasible"]
    return out


def validate_run(T, samples, horizon):
    """Check the run-level arguments of the search of eq. (31): the sampling period ``T > 0``
    (s), the number of samples K >= 1 and the horizon N >= 1 (keys ``T``, ``samples``,
    ``horizon``).

    Returns
    -------
    (float, int, int)
        ``T``, K and N.
    """
    T = as_finite("T", T, "must be a finite number > 0 (s)")
    if T <= 0.0:
        raise ConfigError("T", T, "must be a finite number > 0 (s)")
    return T, as_int("samples", samples, 1), as_int("horizon", horizon, 1)
