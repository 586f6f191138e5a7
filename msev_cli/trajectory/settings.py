"""The ``trajectory`` configuration section: its keys and rules (no numba, no SciPy)."""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import ConfigError
from ..validators import as_finite, as_int

__all__ = ["ALONG", "load_config", "validate"]

#: The two ways of evaluating Z_nom: at the aircraft's X, or at the time t.
ALONG = ("x", "time")


def validate(section):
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
    if along not in ALONG:
        raise ConfigError("trajectory.along", along, f"must be one of {list(ALONG)}")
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
    samples = as_int("trajectory.samples", section["samples"], 1)
    return {
        "name": name,
        "kind": "waypoints",
        "along": along,
        "waypoints": pairs,
        "airspeed": airspeed,
        "altitude0": altitude0,
        "samples": int(samples),
    }


def load_config(name="paper", **overrides):
    """The section of ``conf/trajectory/{name}.yaml`` with top-level keys replaced by
    ``overrides``, as a plain dict, not validated (:func:`validate` checks it).

    Examples
    --------
    >>> section = load_config("short", along="time")
    """
    from importlib import resources

    import yaml

    root = resources.files("msev_cli.conf") / "trajectory"
    path = root / f"{name}.yaml" if isinstance(name, str) else None
    if path is None or not path.is_file():
        names = sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))
        raise ConfigError("trajectory", name, f"no such trajectory config; available: {names}")
    return {**yaml.safe_load(path.read_text(encoding="utf-8")), **overrides}
