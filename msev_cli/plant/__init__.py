"""The plant: a nonlinear 6-DOF aircraft (default: the Aerosonde UAV) and its linear models.

Public API::

    from msev_cli.plant import load
    plant = load("aerosonde")                 # conf/plant/aerosonde.yaml, with overrides
    xdot = plant.derivatives(x, u)            # bare airframe, eq. (28)
    x1 = plant.step(x, u_cmd, T=0.5)          # one sample, inner loops closed
    tr = plant.trim(25.0, 100.0)              # steady flight
    A, B = plant.linearize(tr.x, tr.u)        # 12 x 12, 12 x 3
    Ad, Bd = plant.discretize(A, B, 0.5)      # exact ZOH

Compiled kernels for other numba code: :func:`msev_cli.plant.integrate.step` and
:func:`msev_cli.plant.integrate.domain_error`. See ``docs/aircraft.md``.
"""

from collections.abc import Mapping
from importlib import resources

from msev_cli.errors import ConfigError

from . import state
from .config import to_dict, validate_aircraft

__all__ = [
    "Aircraft",
    "ArmaxPlant",
    "ForcesMoments",
    "TrimResult",
    "load",
    "load_config",
    "from_config",
    "validate",
    "state",
]


# The plant classes are imported when first asked for, so that validating a configuration
# (``validate``, run before every job of a sweep) does not load the aircraft model and SciPy's
# solvers. numba is still loaded there, by the nominal and trajectory modules' validators.
_LAZY = {
    "Aircraft": ".aircraft",
    "ForcesMoments": ".aircraft",
    "TrimResult": ".trim",
    "ArmaxPlant": ".armax",
}


def __getattr__(name):
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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


def load_config(name="aerosonde", **overrides):
    """The plant section ``conf/plant/{name}.yaml`` with ``overrides`` merged in, as a dict.

    Keys of ``overrides`` may be dotted (``**{"thrust.rule": "fixed"}``) or nested mappings
    (``lateral={"enabled": False}``). No Hydra global state is touched.
    """
    from omegaconf import OmegaConf

    path = resources.files("msev_cli.conf") / "plant" / f"{name}.yaml"
    if not path.is_file():
        available = sorted(
            p.name[:-5] for p in (resources.files("msev_cli.conf") / "plant").iterdir()
            if p.name.endswith(".yaml")
        )  # fmt: skip
        raise ConfigError("plant", name, f"no such plant config; available: {available}")
    base = OmegaConf.create(path.read_text(encoding="utf-8"))
    merged = OmegaConf.merge(base, OmegaConf.create(_nest(overrides)))
    return OmegaConf.to_container(merged, resolve=True)


def validate(section, *, T=None, T_key="T"):
    """Check a ``plant`` config section before any work; raise :class:`ConfigError`.

    Dispatches on ``kind``: ``aircraft`` (this package) or ``armax`` (``msev_cli.plant.armax``,
    when it provides ``validate``).

    Parameters
    ----------
    section : Mapping
        The ``plant`` section.
    T : float, optional
        Sampling period [s], to check ``T > 0`` and ``dt_sub <= T``.
    T_key : str
        Config key of ``T``, for the message.
    """
    cfg = to_dict(section)
    kind = cfg.get("kind")
    if kind == "aircraft":
        validate_aircraft(cfg, T=T, T_key=T_key)
    elif kind == "armax":
        from . import armax

        if hasattr(armax, "validate"):
            armax.validate(section)
    else:
        raise ConfigError("plant.kind", kind, "must be 'aircraft' or 'armax'")


def from_config(section, **kwargs):
    """Build the plant of a composed ``plant`` section, dispatching on ``kind``."""
    cfg = to_dict(section)
    kind = cfg.get("kind")
    if kind == "aircraft":
        from .aircraft import Aircraft

        return Aircraft.from_config(cfg, **kwargs)
    if kind == "armax":
        from .armax import ArmaxPlant

        return ArmaxPlant.from_config(section, **kwargs)
    raise ConfigError("plant.kind", kind, "must be 'aircraft' or 'armax'")


def load(name="aerosonde", **overrides):
    """The configured plant ``conf/plant/{name}.yaml``, with overrides (see :func:`load_config`).

    Examples
    --------
    >>> plant = load("aerosonde")
    >>> plant = load("aerosonde", mass_rate=-1e-3, lateral={"enabled": False})
    """
    return from_config(load_config(name, **overrides))
