"""The controller registry: every control law, its configuration keys and its cases.

Each module listed in :data:`LAW_MODULES` defines ``LAW``, a :class:`~msev_cli.controllers.base.Law`.
A case name (``cases=[adaptive, fixed, ...]``) resolves here to its law; nothing else in msev
lists the case names. Adding a controller is a module of this package with its ``LAW``, its name
in :data:`LAW_MODULES`, and its keys in ``conf/controller/laws.yaml``.
"""

from __future__ import annotations

import functools
from importlib import import_module

from ..errors import ConfigError
from ..validators import as_float

__all__ = [
    "COMMON_KEYS",
    "LAW_MODULES",
    "case",
    "case_names",
    "laws",
    "make_controller",
    "validate",
]

#: The modules of this package that define a control law (``LAW``).
LAW_MODULES = ("msev",)

#: Keys of the ``controller`` section that every law shares: the bound on the correction.
COMMON_KEYS = ("du_max",)


@functools.cache
def laws():
    """Every registered :class:`~msev_cli.controllers.base.Law`, in :data:`LAW_MODULES` order."""
    return tuple(import_module(f".{name}", __package__).LAW for name in LAW_MODULES)


@functools.cache
def _cases():
    out = {}
    for law in laws():
        for spec in law.cases:
            if spec.name in out:
                raise RuntimeError(f"case {spec.name!r} is registered twice")
            out[spec.name] = (law, spec)
    return out


def case_names():
    """All case names, in registration order."""
    return tuple(_cases())


def case(name):
    """``(law, case)`` of a case name; ConfigError naming the registered ones otherwise."""
    try:
        return _cases()[name]
    except (KeyError, TypeError):
        raise ConfigError("cases", name, f"must be one of {', '.join(case_names())}") from None


def validate(section, order):
    """Check the ``controller`` section for a model of order ``order``; return it normalised.

    Every key must belong to :data:`COMMON_KEYS` or to a law; each law validates its own keys
    (:attr:`~msev_cli.controllers.base.Law.validate`).
    """
    known = set(COMMON_KEYS).union(*(law.keys for law in laws()))
    for key in section:
        if key not in known:
            raise ConfigError(f"controller.{key}", section[key],
                              "unknown key (msev run --help lists the keys)")  # fmt: skip
    out = dict(section)
    du_max = section.get("du_max")
    out["du_max"] = None if du_max is None else as_float("controller.du_max", du_max, low=0.0)
    for law in laws():
        out.update(law.validate(section, order))
    return out


def make_controller(name, config, theta_prior=None):
    """The controller of case ``name`` for a validated ``config``.

    Parameters
    ----------
    name : str
        A registered case name.
    config : dict
        A configuration validated by :func:`msev_cli.schema.validate`.
    theta_prior : array_like, optional
        The model [a, b, d] the case starts from (or, when it does not adapt, holds); None means
        ``model.theta0`` (zeros when that is unset).
    """
    law, spec = case(name)
    return law.build(spec, config, theta_prior)
