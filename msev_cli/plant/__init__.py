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

Plant kinds (``plant.kind``), each a subpackage: :mod:`.aircraft` (the 6-DOF model, its forces,
trim, linearisation, its compiled nominal search and its loop plant), :mod:`.jsbsim` (everything
JSBSim, including its nominal search and its prior) and :mod:`.armax` (the known linear plant).
:data:`KINDS` maps a kind to the module that puts it in the loop; :mod:`.loop` documents that
protocol, and :mod:`.flight` holds what the two aircraft kinds share. See ``docs/aircraft.md``,
``docs/extending.md`` and ``docs/architecture.md``.
"""

from importlib import import_module

from ..errors import ConfigError
from ..lazy import lazy_namespace
from .presets import load_config
from .presets import truth_section as truth_section  # re-exported

#: Plant kind (``plant.kind``) -> the module of this package that validates its configuration
#: and builds its loop plant (the protocol of :mod:`msev_cli.plant.loop`). Each is light to
#: import: validating a configuration loads neither numba nor SciPy.
KINDS = {"aircraft": "aircraft.loop", "armax": "armax.loop", "jsbsim": "jsbsim.loop"}

# The plant classes are imported when first asked for, so that validating a configuration
# (``validate``, run before every job of a sweep) loads neither the aircraft model, numba nor
# SciPy's solvers.
__all__, __getattr__, __dir__ = lazy_namespace(
    __name__,
    {
        "Aircraft": "aircraft.model",
        "ForcesMoments": "aircraft.model",
        "TrimResult": "aircraft.trim",
        "ArmaxPlant": "armax.loop",
        "LoopPlant": "loop",
    },
    eager=(
        "KINDS",
        "from_config",
        "kind_module",
        "load",
        "load_config",
        "truth_section",
        "validate",
    ),  # fmt: skip
)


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
    from .aircraft.config import to_dict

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
