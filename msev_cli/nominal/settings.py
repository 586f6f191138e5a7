"""The ``nominal`` configuration section of eq. (31): its defaults and its rules.

The section is validated once, by the run schema (through
:func:`msev_cli.plant.aircraft.loop.validate`) or by
:func:`msev_cli.plant.aircraft.nominal.compute_nominal` for plain arguments; the search, the cache key and
the cache trust the dict :func:`validate` returns. This module loads neither numba nor SciPy, so
that validating a configuration (before every job of a sweep) stays cheap.

The horizon N is bounded twice (:func:`check_horizon`, which the run schema calls): by the run's
length, N <= K (:func:`validate_run`), and by the search's cost, which a run states before any
work as :func:`msev_cli.memory.check` states its memory (:func:`search_seconds`,
:data:`MAX_SEARCH_SECONDS`).
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import ConfigError
from ..validators import as_finite, as_int, unknown_key_rule

__all__ = [
    "DEFAULTS",
    "EVALUATIONS",
    "MAX_SEARCH_SECONDS",
    "METHODS",
    "check_horizon",
    "search_seconds",
    "validate",
    "validate_run",
]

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
            rule = unknown_key_rule(key, DEFAULTS, prefix="nominal.")
            raise ConfigError(f"nominal.{key}", section[key], rule)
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


def validate_run(T, samples, horizon, samples_key="samples"):
    """Check the run-level arguments of the search of eq. (31): the sampling period ``T > 0``
    (s), the number of samples K >= 1 and the horizon 1 <= N <= K (keys ``T``, ``samples``,
    ``horizon``).

    Why N <= K: the search at sample k holds δE over the samples k … k+N−1 and compares Z with
    Z_nom at (k+N)T. With N > K even the first sample's prediction ends after the run's last
    sample: no sample of the run is ever the one aimed at, and every prediction flies the plant
    past the end of the run (``horizon=100000`` on the 1200 samples of ``trajectory=paper`` asks
    each of its ~7200 predictions for 14 hours of flight).

    Parameters
    ----------
    samples_key : str
        How the message names K: ``"samples"``, or where K came from (``"samples (the
        trajectory's)"`` when the run's ``samples`` is null).

    Returns
    -------
    (float, int, int)
        ``T``, K and N.
    """
    T = as_finite("T", T, "must be a finite number > 0 (s)")
    if T <= 0.0:
        raise ConfigError("T", T, "must be a finite number > 0 (s)")
    K, N = as_int("samples", samples, 1), as_int("horizon", horizon, 1)
    if N > K:
        raise ConfigError(
            "horizon", N,
            f"must be <= {samples_key} = {K}: the prediction of eq. (31) from sample k ends at "
            "sample k + horizon, so a longer horizon ends every prediction after the run's end",
        )  # fmt: skip
    return T, K, N


#: Cost evaluations per sample of each optimiser (each an N-sample prediction), as measured on
#: the 1200 samples of ``trajectory=paper`` (docs/benchmarks.md, "Nominal control": bounded 6.0,
#: secant 2.29-2.35, Nelder-Mead 22.0; bounded needs up to 9 at long horizons, 28 at N = 1).
EVALUATIONS = {"bounded": 6.0, "secant": 2.3, "nelder-mead": 22.0}

#: The longest nominal search that a run may plan, in seconds of the development machine
#: (:func:`search_seconds`). The shipped runs take at most a few minutes (JSBSim at N = 20: about
#: 2 min; the Aerosonde at N = 20: 7 s); a search beyond half an hour is a typo or a horizon far
#: beyond the trajectory's features, and runs without a line of output when stderr is not a
#: terminal. The search runs once per configuration and is cached.
MAX_SEARCH_SECONDS = 1800.0


def search_seconds(config, cost) -> float:
    """Estimated seconds of the nominal search of a validated ``config``: K samples, each
    :data:`EVALUATIONS` predictions of N samples, plus the one-sample advance.

    ``cost = (steps, step_seconds, prediction_seconds)`` is the plant kind's
    (``prediction_cost(config)`` of its module): integrator steps per predicted sample, seconds
    per step, and seconds per prediction beyond its steps, measured on the development machine.
    """
    steps, step, per_prediction = cost
    K, N = int(config["samples"]), int(config["horizon"])
    evaluations = EVALUATIONS[config["nominal"]["method"]]
    return K * (evaluations * (N * steps * step + per_prediction) + steps * step)


def _duration(seconds):
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.0f} days"


def check_horizon(config, cost, samples_key="samples") -> None:
    """Raise ConfigError naming ``horizon`` when a validated ``config`` of a kind with the
    nominal search has N > K (:func:`validate_run`), or when the search would take more than
    :data:`MAX_SEARCH_SECONDS` (:func:`search_seconds` at the kind's ``cost``)."""
    validate_run(config["T"], config["samples"], config["horizon"], samples_key)
    seconds = search_seconds(config, cost)
    if seconds <= MAX_SEARCH_SECONDS:
        return
    K, N, method = config["samples"], config["horizon"], config["nominal"]["method"]
    steps, step = cost[0], cost[1]
    raise ConfigError(
        "horizon", N,
        f"the nominal search would take about {_duration(seconds)} (samples={K} x horizon={N} x "
        f"{steps} plant steps x ~{EVALUATIONS[method]:g} evaluations of "
        f"nominal.method={method}, ~{step * 1e6:.0f} µs a step), more than the bound of "
        f"{_duration(MAX_SEARCH_SECONDS)}; use a smaller horizon or fewer samples",
    )  # fmt: skip
