"""Composing configurations with Hydra, and checking every job of a sweep before any work.

The composition service that ``msev run``, :mod:`msev_cli.claims`, the benchmarks and the tests
use. It touches Hydra's global state (``GlobalHydra``) and clears it again; nothing below the CLI
layer does.
"""

from __future__ import annotations

import itertools
from importlib.resources import files

from ..errors import ConfigError

__all__ = ["CONFIG_MODULE", "compose_config", "expand_overrides", "override_axes", "prevalidate"]

CONFIG_MODULE = "msev_cli.conf"


def _group_options(group):
    root = files(CONFIG_MODULE) / group
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def override_axes(args, hydra=False):
    """The overrides of ``args`` as sweep axes: one list of ``key=value`` lines per override (one
    line unless it sweeps), for msev's keys, or with ``hydra=True`` for Hydra's own."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from ..schema import is_hydra_key

    axes = []
    for override in OverridesParser.create().parse_overrides(args):
        key = override.get_key_element()
        if is_hydra_key(key) != hydra:
            continue
        if override.is_sweep_override():
            axes.append([f"{key}={v}" for v in override.sweep_string_iterator()])
        else:
            axes.append([override.input_line])
    return axes


def expand_overrides(args):
    """All jobs' override lists for ``args`` (the cartesian product of sweeps), hydra.* excluded."""
    return [list(combo) for combo in itertools.product(*override_axes(args))]


def compose_config(overrides=()):
    """Compose the configuration for ``overrides`` as a plain dict (no Hydra objects).

    Usable from a notebook: ``validate(compose_config(["plant=armax", "model.order=2"]))``.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            cfg = compose(config_name="config", overrides=list(overrides))
            return OmegaConf.to_container(cfg, resolve=True)
    finally:
        GlobalHydra.instance().clear()


def first_line(exc):
    """The first line of an exception's message, or its type's name when it has none."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _no_such_option(group, value, options):
    return (
        f"invalid config: {group}={value}: no such option in group '{group}' "
        f"(available: {', '.join(options)})"
    )


def _composition_error(exc, overrides):
    """One line for a Hydra composition error."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException):
        for item in overrides:
            group, _, value = item.lstrip("+~").partition("=")
            if "." not in group and (files(CONFIG_MODULE) / group).is_dir():
                options = _group_options(group)
                if value not in options:
                    return _no_such_option(group, value, options)
    return f"invalid config: {first_line(exc)}"


def _hydra_config_problem(args):
    """One line for a ``hydra/...`` choice or a ``hydra.*`` value that Hydra would refuse, or None.

    :func:`prevalidate` checks the jobs' own configuration without Hydra's section. This composes
    that section once with the ``hydra`` overrides (once per value of a sweep over them), so that
    ``hydra/launcher=jobllib`` or ``hydra.launcher.n_jobs=two`` also stops with one line.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException, MissingConfigException
    from omegaconf.errors import OmegaConfBaseException

    axes = override_axes(args, hydra=True)
    if not axes:
        return None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            loader = GlobalHydra.instance().config_loader()
            for lines in itertools.product(*axes):
                lines = list(lines)
                try:
                    compose(config_name="config", overrides=lines, return_hydra_config=True)
                except MissingConfigException:
                    for line in lines:
                        group, _, value = line.lstrip("+~").partition("=")
                        options = loader.get_group_options(group) if "/" in group else []
                        if "/" in group and value not in options:
                            return _no_such_option(group, value, options)
                    raise
                except (HydraException, OmegaConfBaseException) as exc:
                    parts = [first_line(exc).rstrip(".")]
                    if exc.__cause__ is not None and str(exc.__cause__).strip():
                        parts.append(first_line(exc.__cause__))
                    return "invalid config: " + ": ".join(parts)
    finally:
        GlobalHydra.instance().clear()
    return None


def _is_group(key):
    return (files(CONFIG_MODULE) / key.lstrip("+~")).is_dir()


#: Hydra settings that change what a job's composition finds, so the up-front check uses them too.
COMPOSITION_KEYS = ("hydra.searchpath",)


def _composition_settings(args):
    """The ``hydra.searchpath=...`` overrides of ``args`` (a user's own config directory)."""
    return [a for a in args if a.split("=", 1)[0].lstrip("+") in COMPOSITION_KEYS]


def _job_configs(jobs, settings=()):
    """Yield (overrides, plain config or exception) for every job, composing as little as possible.

    Hydra composes in about 0.2 s. Jobs that differ only in plain values (``seed=3``, not a group
    choice such as ``plant=armax``) share one composition: the values are applied to a copy of it
    the way Hydra applies them (``OmegaConf.update`` with merge, in struct mode, so an unknown key
    is still an error).
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    parser = OverridesParser.create()
    composed = {}
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            for overrides in jobs:
                try:
                    parsed = parser.parse_overrides(overrides)
                    structural = [*settings] + [
                        o.input_line for o in parsed if o.is_delete() or _is_group(o.key_or_group)
                    ]
                    base_key = tuple(structural)
                    if base_key not in composed:
                        composed[base_key] = compose(config_name="config", overrides=structural)
                    cfg = composed[base_key].copy()
                    for o in parsed:
                        if o.input_line in structural:
                            continue
                        try:
                            OmegaConf.update(
                                cfg, o.key_or_group, o.value(), merge=True, force_add=o.is_add()
                            )
                        except OmegaConfBaseException:
                            rule = "no such key in the configuration (msev run --help lists them)"
                            raise ConfigError(o.key_or_group, o.value(), rule) from None
                    yield overrides, OmegaConf.to_container(cfg, resolve=True)
                except (ConfigError, HydraException, OmegaConfBaseException) as exc:
                    yield overrides, exc
    finally:
        GlobalHydra.instance().clear()


def prevalidate(args):
    """Compose and validate every job of ``args``; return the first error line, or None."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from ..schema import validate

    try:
        jobs = expand_overrides(args)
        problem = _hydra_config_problem(args)
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        return f"invalid override: {first_line(exc)}"
    if problem:
        return problem
    for overrides, cfg in _job_configs(jobs, _composition_settings(args)):
        if isinstance(cfg, ConfigError):
            return str(cfg)
        if isinstance(cfg, Exception):
            return _composition_error(cfg, overrides)
        try:
            validate(cfg)
        except ConfigError as exc:
            return str(exc)
    return None
