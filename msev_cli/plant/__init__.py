"""The plant: a nonlinear 6-DOF aircraft (default: the Aerosonde UAV), the known linear test plant,
and the loop-plant protocol that puts either in the closed loop of Fig. 1.

Public API::

    from msev_cli.plant import load
    plant = load("aerosonde")                 # conf/plant/aerosonde.yaml, validated, with overrides
    xdot = plant.derivatives(t, x, u)         # bare airframe, eq. (28)
    x1 = plant.step(t, x, u_cmd, T=0.5)       # one sample, inner loops closed
    tr = plant.trim(25.0, 100.0)              # steady flight
    A, B = plant.linearize(t, tr.x, tr.u)     # 12 x 12, 12 x 3
    Ad, Bd = plant.discretize(A, B, 0.5)      # exact ZOH

Plant kinds (``plant.kind``) and the modules that put them in the loop (:mod:`.loop` documents
the protocol): :data:`KINDS`. Compiled kernels for other numba code:
:func:`msev_cli.plant.integrate.step` and :func:`msev_cli.plant.integrate.domain_error`. See
``docs/aircraft.md`` and ``docs/extending.md``.
"""

from importlib import import_module

from msev_cli.errors import ConfigError

from . import state
from .presets import load_config, truth_section

__all__ = [
    "KINDS",
    "Aircraft",
    "ArmaxPlant",
    "ForcesMoments",
    "LoopPlant",
    "TrimResult",
    "from_config",
    "kind_module",
    "load",
    "load_config",
    "state",
    "truth_section",
    "validate",
]

#: Plant kind (``plant.kind``) -> the module of this package that validates its configuration
#: and builds its loop plant (the protocol of :mod:`msev_cli.plant.loop`). Each is light to
#: import: validating a configuration loads neither numba nor SciPy.
KINDS = {"aircraft": "aircraft_loop", "armax": "armax", "jsbsim": "jsbsim_loop"}

# The plant classes are imported when first asked for, so that validating a configuration
# (``validate``, run before every job of a sweep) loads neither the aircraft model, numba nor
# SciPy's solvers.
_LAZY = {
    "Aircraft": ".aircraft",
    "ForcesMoments": ".aircraft",
    "TrimResult": ".trim",
    "ArmaxPlant": ".armax",
    "LoopPlant": ".loop",
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def kind_module(kind):
    """The module of plant kind ``kind``; ConfigError naming ``plant.kind`` for an unknown one."""
    if not isinstance(kind, str) or kind not in KINDS:
        raise ConfigError("plant.kind", kind, f"must be one of {', '.join(KINDS)}")
    return import_module(f".{KINDS[kind]}", __name__)


def validate(section, *, T=None, T_key="T"):
    """Check a ``plant`` config section before any work; raise :class:`ConfigError`.

    Dispatches on ``kind`` to the kind's module (:data:`KINDS`).

    Parameters
    ----------
    section : Mapping
        The ``plant`` section.
    T : float, optional
        Sampling period [s], to check ``T > 0`` and ``dt_sub <= T`` (aircraft).
    T_key : str
        Config key of ``T``, for the message.

    Returns
    -------
    dict
        The section as a plain dict.
    """
    from .aircraft_config import to_dict

    cfg = to_dict(section)
    return kind_module(cfg.get("kind")).validate_plant(cfg, T=T, T_key=T_key)


def from_config(section, *, T=0.5):
    """The plant model of a validated ``plant`` section: an :class:`Aircraft` (for the sampling
    period ``T``) or an :class:`ArmaxPlant`."""
    return kind_module(section.get("kind")).from_config(section, T=T)


def load(name="aerosonde", *, T=0.5, **overrides):
    """The configured plant ``conf/plant/{name}.yaml``, with overrides (see :func:`load_config`),
    validated.

    Examples
    --------
    >>> plant = load("aerosonde")
    >>> plant = load("aerosonde", mass_rate=-1e-3, lateral={"enabled": False})
    """
    section = validate(load_config(name, **overrides), T=T)
    return from_config(section, T=T)
