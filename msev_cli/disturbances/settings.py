"""The ``disturbance`` configuration section: its kinds, keys, defaults and rules.

This module is the leaf of the package: it imports nothing of msev but
:mod:`msev_cli.validators` and :mod:`msev_cli.errors`, and neither numpy nor SciPy, so validating a
configuration (before every job of a sweep) stays cheap. :func:`validate` runs once, when the run's
configuration is validated; :func:`~msev_cli.disturbances.generator.make_turbulence` then takes the
section it returned as it is.

The option names of the models (:data:`FREQUENCY_UNITS`, :data:`DRYDEN_VARIANTS`, :data:`AXES`) are
defined here and used by the models, so that the configuration and the code accept the same words.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..errors import ConfigError
from ..validators import as_choice, as_float

__all__ = [
    "AXES",
    "DEFAULTS",
    "DRYDEN_VARIANTS",
    "FREQUENCY_UNITS",
    "HIGH_ALTITUDE_POLICIES",
    "KINDS",
    "validate",
]

#: The turbulence models: none, eq. (35), MIL-F-8785C Dryden, MIL-F-8785C von Kármán.
KINDS = ("none", "paper", "dryden", "von_karman")

#: The body-axis gust components, in the order of the generated vector [u_g, v_g, w_g].
AXES = ("u", "v", "w")

#: Units of the zeros and poles of eq. (35): spatial (ω = ΩV) or temporal.
FREQUENCY_UNITS = ("rad/m", "rad/s")

#: Conventions of the Dryden scale lengths (the translational spectra are the same).
DRYDEN_VARIANTS = ("mil-f-8785c", "mil-hdbk-1797")

#: What to do above the low-altitude model (1000 ft): hold its 1000 ft values, or stop the case.
HIGH_ALTITUDE_POLICIES = ("clamp", "raise")

#: Defaults of every key, per kind; ``conf/disturbance/*.yaml`` carry the same values.
DEFAULTS = {
    "none": {},
    "paper": {"frequency_unit": "rad/m", "gain": 1.0, "axes": list(AXES)},
    "dryden": {
        "W20": 7.72,  # m/s: 15 kt, "light" turbulence in MIL-F-8785C
        "variant": "mil-f-8785c",
        "high_altitude": "clamp",
        "axes": list(AXES),
    },
    "von_karman": {"W20": 7.72, "high_altitude": "clamp", "axes": list(AXES)},
}

_KEYS = {kind: set(d) | {"kind"} for kind, d in DEFAULTS.items()}


def validate(section: Mapping | None) -> dict:
    """Check a ``disturbance`` section and return it normalised, defaults filled in.

    Parameters
    ----------
    section : Mapping or None
        The section as composed (a dict or an OmegaConf ``DictConfig``); None means ``kind: none``.
        ``kind`` must be one of :data:`KINDS`; the other keys must belong to that kind (see
        :data:`DEFAULTS` and docs/turbulence.md); missing keys take their defaults.

    Returns
    -------
    dict
        ``kind`` and every key of that kind: ``gain`` and ``W20`` as floats, ``axes`` as a list in
        the order of :data:`AXES`. This is the section that
        :func:`~msev_cli.disturbances.generator.make_turbulence` expects.

    Raises
    ------
    ConfigError
        Naming the first key that breaks its rule.
    """
    if section is None:
        return {"kind": "none"}
    if not isinstance(section, Mapping):
        raise ConfigError("disturbance", section, "must be a mapping with a 'kind' key")
    kind = as_choice("disturbance.kind", section.get("kind"), KINDS)
    for key in section:
        if key not in _KEYS[kind]:
            allowed = ", ".join(sorted(_KEYS[kind]))
            raise ConfigError(
                f"disturbance.{key}", section[key], f"is not a key of kind {kind} ({allowed})"
            )
    out = {"kind": kind, **DEFAULTS[kind]}
    out.update({k: section[k] for k in section})
    if "frequency_unit" in out:
        as_choice("disturbance.frequency_unit", out["frequency_unit"], FREQUENCY_UNITS)
    if "gain" in out:
        out["gain"] = as_float("disturbance.gain", out["gain"], low=0.0)
    if "W20" in out:
        value = out["W20"]
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value < 0:
            raise ConfigError("disturbance.W20", value, "must be >= 0 (wind speed at 20 ft, m/s)")
        out["W20"] = as_float("disturbance.W20", value, low=0.0)
    if "variant" in out:
        as_choice("disturbance.variant", out["variant"], DRYDEN_VARIANTS)
    if "high_altitude" in out:
        as_choice("disturbance.high_altitude", out["high_altitude"], HIGH_ALTITUDE_POLICIES)
    if "axes" in out:
        out["axes"] = _axes(out["axes"])
    return out


def _axes(axes) -> list:
    """``axes`` as a list of distinct component names in the order of :data:`AXES`."""
    if (
        isinstance(axes, (str, bytes))
        or not isinstance(axes, Sequence)
        or not all(isinstance(a, str) and a in AXES for a in axes)
        or len(set(axes)) != len(axes)
    ):
        raise ConfigError("disturbance.axes", axes, "must be a list of distinct names from u, v, w")
    return [a for a in AXES if a in axes]
