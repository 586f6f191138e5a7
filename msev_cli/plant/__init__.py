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

from collections.abc import Mapping
from importlib import import_module, resources

from msev_cli.errors import ConfigError

from . import state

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
KINDS = {"aircraft": "aircraft_loop", "armax": "armax"}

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


def _nest(overrides):
    """``{"thrust.rule": "fixed", "lateral": {"enabled": False}}`` -> a nested dict."""
    nested = {}
    for key, value in overrides.items():
        parts = str(key).split(".")
        node = nested
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        if isinstance(value, Mapping):
            node = node.setdefault(parts[-1], {})
            node.update(_nest(value))
        else:
            node[parts[-1]] = value
    return nested


def _config_names():
    root = resources.files("msev_cli.conf") / "plant"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def load_config(name="aerosonde", key="plant", **overrides):
    """The plant section of ``conf/plant/{name}.yaml`` with ``overrides`` merged in, as a dict.

    A file with the ``# @package _global_`` header (one that also sets run-level defaults, such
    as ``armax.yaml``) holds its plant section under ``plant:``; that section is returned. Keys of
    ``overrides`` may be dotted (``**{"thrust.rule": "fixed"}``) or nested mappings
    (``lateral={"enabled": False}``). No Hydra global state is touched.

    Parameters
    ----------
    name : str
        The configuration's name (the file name without ``.yaml``).
    key : str
        The config key that named it, for the error message.
    """
    from omegaconf import OmegaConf

    path = resources.files("msev_cli.conf") / "plant" / f"{name}.yaml"
    if not isinstance(name, str) or not path.is_file():
        raise ConfigError(key, name, f"no such plant config; available: {_config_names()}")
    text = path.read_text(encoding="utf-8")
    base = OmegaConf.create(text)
    if "@package _global_" in text.split("\n", 1)[0]:
        base = base["plant"]
    merged = OmegaConf.merge(base, OmegaConf.create(_nest(overrides)))
    return OmegaConf.to_container(merged, resolve=True)


def truth_section(truth, model):
    """The plant section of the true plant named by the ``truth`` key, or None.

    Parameters
    ----------
    truth : None, str or Mapping
        None: the model itself (the kind applies its own mismatch); a name of ``conf/plant``; or
        a whole plant section.
    model : Mapping
        The model's ``plant`` section: the truth must be of the same kind.
    """
    if truth is None:
        return None
    section = load_config(truth, key="truth") if isinstance(truth, str) else truth
    if not isinstance(section, Mapping):
        raise ConfigError("truth", truth, "must be null, a plant config name or a plant section")
    if section.get("kind") != model.get("kind"):
        raise ConfigError(
            "truth", truth,
            f"is a {section.get('kind')} plant; the model (plant) is {model.get('kind')}: the "
            "truth must be of the same kind",
        )  # fmt: skip
    return dict(section)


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
