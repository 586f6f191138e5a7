"""The configuration schema: key names, types, ranges and one-line errors.

:func:`validate` takes the composed configuration as a plain mapping (no Hydra objects) and returns a
normalised copy in which every value has its documented type and shape. It raises
:class:`~msev_cli.errors.ConfigError` naming the key, the value and the rule at the first violation,
before any simulation work starts. The plant and disturbance sections are checked by the
``validate`` function of the module that owns them; the trajectory and nominal sections here
(:func:`validate_trajectory`, :func:`validate_nominal`, re-exported as ``trajectory.validate`` and
``nominal.validate``), because their modules hold compiled kernels and checking a configuration
should not load numba.
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Mapping, Sequence

from .errors import ConfigError

CASES = ("adaptive", "fixed", "open_loop")

#: every key the configuration may hold, per section (plant, trajectory, nominal and disturbance
#: sections are checked by their own modules; ``paper`` belongs to ``+experiment=paper``)
KEYS = {
    "": {
        "T", "samples", "seed", "cases", "horizon", "progress", "cache_dir", "resume",
        "max_error", "noise", "mismatch", "prior", "plant", "model", "controller", "trajectory",
        "nominal", "disturbance", "paper",
    },
    "model": {"order", "p0", "theta0", "forgetting", "residual", "max_trace", "reset_trace"},
    "controller": {"W", "S", "U", "du_max", "project_d", "denominator_min"},
    "noise": {"var"},
    "mismatch": {"mass_scale", "mass_rate", "altitude_offset"},
    "prior": {"samples", "dither_std", "p0"},
}  # fmt: skip


def is_hydra_key(key: str) -> bool:
    """Whether an override key (``+``/``~`` prefixes allowed) sets Hydra's own configuration
    (``hydra.launcher.n_jobs``, ``hydra/launcher``), not msev's."""
    key = key.lstrip("+~")
    return key == "hydra" or key.startswith(("hydra.", "hydra/"))


def check_keys(cfg: Mapping) -> None:
    """Raise ConfigError for a key that no part of msev reads (a typo, or a stray ``+key=``)."""
    for section, allowed in KEYS.items():
        node = cfg if not section else cfg.get(section)
        if not isinstance(node, Mapping):
            continue
        for key in node:
            if key not in allowed:
                name = f"{section}.{key}" if section else str(key)
                raise ConfigError(name, node[key], "unknown key (msev run --help lists the keys)")


RESIDUALS = ("posterior", "prior")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def as_finite(key, value, rule="must be a finite number"):
    """Return ``value``, any finite real number (numpy scalars included), as a float; else raise
    ConfigError naming ``key`` with ``rule``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(key, value, rule)
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(key, value, rule)
    return value


def as_int(key, value, minimum=None):
    """Return ``value`` (an int, a numpy integer or an integral float) as an int, or raise
    ConfigError naming ``key``."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        value = int(value)
    if isinstance(value, bool) or not (
        isinstance(value, int) or (isinstance(value, float) and value.is_integer())
    ):
        raise ConfigError(key, value, "must be an integer" + _range_text(minimum, None))
    value = int(value)
    if minimum is not None and value < minimum:
        raise ConfigError(key, value, f"must be an integer >= {minimum}")
    return value


def _range_text(low, high, low_open=False, high_open=False):
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high}")
    return (" " + " and ".join(parts)) if parts else ""


def as_float(key, value, low=None, high=None, low_open=False, high_open=False):
    """Return ``value`` as a finite float within the given range, or raise ConfigError."""
    rule = "must be a finite number" + _range_text(low, high, low_open, high_open)
    if not _is_number(value) or not math.isfinite(float(value)):
        raise ConfigError(key, value, rule)
    value = float(value)
    if low is not None and (value < low or (low_open and value == low)):
        raise ConfigError(key, value, rule)
    if high is not None and (value > high or (high_open and value == high)):
        raise ConfigError(key, value, rule)
    return value


def as_float_list(key, value, length=None, min_length=1):
    """Return ``value`` as a list of finite floats, optionally of an exact length."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(key, value, "must be a list of numbers")
    out = []
    for item in value:
        if not _is_number(item) or not math.isfinite(float(item)):
            raise ConfigError(key, value, "must be a list of finite numbers")
        out.append(float(item))
    if length is not None and len(out) != length:
        raise ConfigError(key, value, f"must have length {length} (the model order)")
    if len(out) < min_length:
        raise ConfigError(key, value, f"must have at least {min_length} element(s)")
    return out


def as_bool(key, value):
    if not isinstance(value, bool):
        raise ConfigError(key, value, "must be true or false")
    return value


def as_choice(key, value, choices):
    if value not in choices:
        raise ConfigError(key, value, f"must be one of {', '.join(map(str, choices))}")
    return value


def pattern_or_list(key, value, n, pattern):
    """Expand a weight given as a scalar (the paper's pattern) or an explicit list of length n.

    ``pattern="diag-first"`` gives W = [w, 0, ..., 0] (eq. 32); ``pattern="ones"`` gives
    S = s·[1, ..., 1] (eq. 33).
    """
    if _is_number(value):
        v = as_float(key, value)
        return [v] + [0.0] * (n - 1) if pattern == "diag-first" else [v] * n
    return as_float_list(key, value, length=n)


def _section(cfg, key):
    value = cfg.get(key)
    if not isinstance(value, Mapping):
        raise ConfigError(key, value, "must be a config group (mapping)")
    return value


def validate(cfg: Mapping) -> dict:
    """Validate a composed configuration and return a normalised plain-dict copy.

    Parameters
    ----------
    cfg : Mapping
        The resolved configuration, e.g. ``OmegaConf.to_container(cfg, resolve=True)``.

    Returns
    -------
    dict
        The same configuration with ``controller.W`` and ``controller.S`` expanded to lists of
        length ``model.order``, ``samples`` resolved and numeric types normalised.

    Raises
    ------
    ConfigError
        At the first key that breaks its rule.
    """
    check_keys(cfg)
    out = copy.deepcopy(dict(cfg))
    out["T"] = as_float("T", cfg.get("T"), low=0.0, low_open=True)
    out["seed"] = as_int("seed", cfg.get("seed"), minimum=0)
    cases = cfg.get("cases")
    if isinstance(cases, str) or not isinstance(cases, Sequence) or not cases:
        raise ConfigError("cases", cases, f"must be a non-empty list of {', '.join(CASES)}")
    for case in cases:
        as_choice("cases", case, CASES)
    if len(set(cases)) != len(cases):
        raise ConfigError("cases", list(cases), "must not repeat a case")
    out["cases"] = list(cases)
    out["horizon"] = validate_horizon(cfg.get("horizon"))
    out["progress"] = as_bool("progress", cfg.get("progress", False))
    out["resume"] = as_bool("resume", cfg.get("resume", False))

    model = dict(_section(cfg, "model"))
    n = model["order"] = as_int("model.order", model.get("order"), minimum=1)
    model["p0"] = as_float("model.p0", model.get("p0"), low=0.0, low_open=True)
    model["forgetting"] = as_float(
        "model.forgetting", model.get("forgetting"), low=0.0, high=1.0, low_open=True
    )
    model["residual"] = as_choice("model.residual", model.get("residual"), RESIDUALS)
    theta0 = model.get("theta0")
    model["theta0"] = None if theta0 is None else as_float_list("model.theta0", theta0, 3 * n)
    out["model"] = model

    ctrl = dict(_section(cfg, "controller"))
    ctrl["W"] = pattern_or_list("controller.W", ctrl.get("W"), n, "diag-first")
    if min(ctrl["W"]) < 0:
        raise ConfigError("controller.W", ctrl["W"], "must be non-negative (W >= 0)")
    ctrl["S"] = pattern_or_list("controller.S", ctrl.get("S"), n, "ones")
    ctrl["U"] = as_float("controller.U", ctrl.get("U"), low=0.0, low_open=True)
    du_max = ctrl.get("du_max")
    ctrl["du_max"] = None if du_max is None else as_float("controller.du_max", du_max, low=0.0)
    out["controller"] = ctrl

    out["max_error"] = as_float("max_error", cfg.get("max_error"), low=0.0, low_open=True)
    noise = dict(_section(cfg, "noise"))
    noise["var"] = as_float("noise.var", noise.get("var"), low=0.0)
    out["noise"] = noise

    plant = _section(cfg, "plant")
    kind = plant.get("kind")
    if kind == "armax":
        from .plant.armax import validate as validate_plant
    elif kind == "aircraft":
        from .plant import validate as validate_plant
    else:
        raise ConfigError("plant.kind", kind, "must be armax or aircraft")
    validate_plant(plant)
    out["plant"] = dict(plant)

    samples = cfg.get("samples")
    if samples is None:
        traj = cfg.get("trajectory") or {}
        samples = traj.get("samples") if kind == "aircraft" else None
    out["samples"] = as_int("samples", samples, minimum=1)
    if kind == "aircraft":
        from . import disturbances

        validate_trajectory(_section(cfg, "trajectory"))
        validate_nominal(_section(cfg, "nominal"))
        disturbances.validate(_section(cfg, "disturbance"))
        mismatch = dict(_section(cfg, "mismatch"))
        mismatch["mass_scale"] = as_float(
            "mismatch.mass_scale", mismatch.get("mass_scale"), low=0.0, low_open=True
        )
        mismatch["mass_rate"] = as_float("mismatch.mass_rate", mismatch.get("mass_rate"))
        mismatch["altitude_offset"] = as_float(
            "mismatch.altitude_offset", mismatch.get("altitude_offset")
        )
        out["mismatch"] = mismatch
        prior = dict(_section(cfg, "prior"))
        prior["samples"] = as_int("prior.samples", prior.get("samples"), minimum=10)
        prior["dither_std"] = as_float(
            "prior.dither_std", prior.get("dither_std"), low=0.0, low_open=True
        )
        out["prior"] = prior
    return out


# --------------------------------------------------------------------------------------------
# the nominal and trajectory sections: their modules hold compiled kernels, so their rules live
# here, and checking a configuration loads no numba

#: The optimisers: bounded scalar methods (Brent; a bounded secant) and the paper's Nelder–Mead.
NOMINAL_METHODS = ("bounded", "secant", "nelder-mead")

#: Defaults of the ``nominal`` section, see ``conf/nominal/default.yaml``.
NOMINAL_DEFAULTS = {
    "method": "bounded",
    "bounds": [-0.25, 0.25],
    "xatol": 1.0e-5,
    "fatol": 1.0e-6,
    "maxiter": 200,
    "window": 0.01,
    "simplex_step": 0.01,
    "snap": 1.0e-3,
    "n_sub": 20,
    "infeasible_run": 20,
    "on_infeasible": "warn",
}

#: The two ways of evaluating Z_nom: at the aircraft's X, or at the time t.
TRAJECTORY_ALONG = ("x", "time")


def validate_horizon(horizon):
    """Check the prediction horizon N (top-level key ``horizon``) and return it as an int."""
    return as_int("horizon", horizon, 1)


def validate_nominal(section):
    """Check a ``nominal`` configuration section and return it normalised, defaults filled in.

    Parameters
    ----------
    section : Mapping or None
        Keys of :data:`NOMINAL_DEFAULTS`; missing keys take the default.

    Returns
    -------
    dict
        Every key of :data:`NOMINAL_DEFAULTS`, with ``bounds`` a list of two floats.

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
        if key not in NOMINAL_DEFAULTS:
            raise ConfigError(f"nominal.{key}", section[key], "unknown key")
    cfg = {**NOMINAL_DEFAULTS, **dict(section)}
    if cfg["method"] not in NOMINAL_METHODS:
        raise ConfigError(
            "nominal.method", cfg["method"], f"must be one of {list(NOMINAL_METHODS)}"
        )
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


def validate_trajectory(section):
    """Check a ``trajectory`` configuration section and return it as a plain, normalised dict.

    Parameters
    ----------
    section : Mapping
        The ``trajectory`` group: ``name``, ``kind``, ``waypoints``, ``airspeed``, ``altitude0``,
        ``samples`` and optionally ``along`` (default ``"x"``).

    Returns
    -------
    dict
        The section with floats for numbers, ``waypoints`` as a list of ``[X, h]`` float pairs and
        ``along`` filled in. Keys are exactly those listed above.

    Raises
    ------
    ConfigError
        When a key is missing, unknown or breaks its rule.
    """
    if not isinstance(section, Mapping):
        raise ConfigError("trajectory", section, "must be a mapping")
    known = {"name", "kind", "along", "waypoints", "airspeed", "altitude0", "samples"}
    for key in section:
        if key not in known:
            raise ConfigError(f"trajectory.{key}", section[key], "unknown key")
    for key in ("name", "kind", "waypoints", "airspeed", "altitude0", "samples"):
        if key not in section:
            raise ConfigError(f"trajectory.{key}", None, "is required")
    name = section["name"]
    if not isinstance(name, str) or not name:
        raise ConfigError("trajectory.name", name, "must be a non-empty string")
    if section["kind"] != "waypoints":
        raise ConfigError("trajectory.kind", section["kind"], "must be 'waypoints'")
    along = section.get("along", "x")
    if along not in TRAJECTORY_ALONG:
        raise ConfigError("trajectory.along", along, f"must be one of {list(TRAJECTORY_ALONG)}")
    points = section["waypoints"]
    rule = "must be a list of at least two [X (m), altitude (m)] pairs of finite numbers"
    if isinstance(points, (str, bytes, Mapping)) or not hasattr(points, "__len__"):
        raise ConfigError("trajectory.waypoints", points, rule)
    if len(points) < 2:
        raise ConfigError("trajectory.waypoints", points, rule)
    pairs = []
    for point in points:
        if isinstance(point, (str, bytes, Mapping)) or not hasattr(point, "__len__"):
            raise ConfigError("trajectory.waypoints", points, rule)
        if len(point) != 2:
            raise ConfigError("trajectory.waypoints", points, rule)
        pairs.append([as_finite("trajectory.waypoints", v, rule) for v in point])
    xs = [p[0] for p in pairs]
    if any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
        raise ConfigError("trajectory.waypoints", points, "X must be strictly increasing")
    airspeed = as_finite("trajectory.airspeed", section["airspeed"])
    if airspeed <= 0.0:
        raise ConfigError("trajectory.airspeed", section["airspeed"], "must be > 0 (m/s)")
    altitude0 = as_finite("trajectory.altitude0", section["altitude0"])
    samples = section["samples"]
    samples = as_int("trajectory.samples", samples, 1)
    return {
        "name": name,
        "kind": "waypoints",
        "along": along,
        "waypoints": pairs,
        "airspeed": airspeed,
        "altitude0": altitude0,
        "samples": int(samples),
    }
