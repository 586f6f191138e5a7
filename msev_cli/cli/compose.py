"""Composing configurations with Hydra, and checking every job of a sweep before any work.

The composition service that ``msev run``, ``msev tune``, :mod:`msev_cli.claims`, the benchmarks
and the tests use. It touches Hydra's global state (``GlobalHydra``) and clears it again; nothing
below the CLI layer does.

Every refusal is one line (``invalid config: KEY=VALUE: RULE``), and an unknown key's rule says
what the user probably meant: the key of another option of a config group (``plant.aircraft is
a key of plant=jsbsim; add plant=jsbsim``, found in ``conf/<group>/*.yaml``), Hydra's ``+``
prefix where adding the key gives a valid configuration (:data:`msev_cli.schema.ADDABLE`), or the
closest known keys of its section (:func:`msev_cli.validators.did_you_mean`). The commands' own
arguments are refused in one line too (:class:`ArgumentParser`).
"""

from __future__ import annotations

import argparse
import functools
import itertools
import re
from collections.abc import Mapping
from importlib.resources import files

from ..errors import ConfigError, UsageError
from ..validators import KEYS_HELP, did_you_mean

__all__ = [
    "CONFIG_MODULE",
    "ArgumentParser",
    "checked_config",
    "compose_config",
    "group_options",
    "expand_overrides",
    "key_owners",
    "override_axes",
    "prevalidate",
]

CONFIG_MODULE = "msev_cli.conf"


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser, whose refusal is one line (a :class:`~msev_cli.errors.UsageError`,
    exit status 2) instead of the usage and the message: ``msev: tune: argument --seeds: ...
    (msev tune --help)``. An unknown option gets the closest known ones."""

    def error(self, message):
        unknown = re.match(r"unrecognized arguments: (.*)", message)
        if unknown:
            known = [s for action in self._actions for s in action.option_strings]
            for word in unknown.group(1).split():
                hint = did_you_mean(word.split("=")[0], known) if word.startswith("-") else ""
                if hint:
                    message += f"; {hint}"
                    break
        raise UsageError(f"{self.prog.removeprefix('msev ')}: {message} ({self.prog} --help)")


def group_options(group):
    """The options of a config ``group`` (``controller``): its ``conf/<group>/*.yaml`` names."""
    root = files(CONFIG_MODULE) / group
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def _groups(root=None, prefix=""):
    """Every config group under ``conf/`` but Hydra's own (``plant``, ``controller/laws``, ...)."""
    root = files(CONFIG_MODULE) if root is None else root
    for entry in sorted(root.iterdir(), key=lambda e: e.name):
        if entry.is_dir() and entry.name not in ("hydra", "__pycache__"):
            group = prefix + entry.name
            if any(p.name.endswith(".yaml") for p in entry.iterdir()):
                yield group
            yield from _groups(entry, group + "/")


def _paths(node, prefix=""):
    """Every dotted key of a nested mapping, the sections' own included."""
    for key, value in node.items():
        path = f"{prefix}{key}"
        yield path
        if isinstance(value, Mapping):
            yield from _paths(value, path + ".")


@functools.lru_cache(maxsize=1)
def _option_keys():
    """``{(group, option): the dotted keys that conf/<group>/<option>.yaml sets}``, each at its
    package: the group's path (``plant.mass``) or, with ``# @package _global_`` in the header,
    the root (``plant.aircraft``, ``mismatch.fuel_burn`` of plant=jsbsim)."""
    import yaml

    out = {}
    for group in _groups():
        for option in group_options(group):
            text = (files(CONFIG_MODULE) / group / f"{option}.yaml").read_text(encoding="utf-8")
            package = group.replace("/", ".")
            for line in text.splitlines():
                if not line.startswith("#"):
                    break
                found = re.match(r"#\s*@package\s+(\S+)", line)
                if found:
                    package = found.group(1)
            data = yaml.safe_load(text) or {}
            data = {k: v for k, v in data.items() if k != "defaults"}
            if package != "_global_":
                for part in reversed(package.split(".")):
                    data = {part: data}
            out[group, option] = set(_paths(data))
    return out


@functools.lru_cache(maxsize=1)
def _default_groups():
    """The groups that ``conf/config.yaml``'s defaults list chooses (``plant``, not ``experiment``)."""
    import yaml

    text = (files(CONFIG_MODULE) / "config.yaml").read_text(encoding="utf-8")
    groups = set()
    for item in yaml.safe_load(text).get("defaults", []):
        if isinstance(item, Mapping):
            for name in item:
                groups.add(str(name).removeprefix("override ").split("@")[0].strip())
    return groups


def key_owners(key):
    """The choices of config groups that define ``key``: ``["plant=jsbsim"]`` for
    ``plant.aircraft``; ``+experiment=paper`` for a group that the defaults list does not choose.
    Read from ``conf/<group>/*.yaml``."""
    owners = []
    for (group, option), keys in _option_keys().items():
        if key in keys:
            owners.append(f"{'' if group in _default_groups() else '+'}{group}={option}")
    return owners


def _owners_rule(key):
    owners = key_owners(key)
    if not owners:
        return ""
    if len(owners) == 1:
        return f"{key} is a key of {owners[0]}; add {owners[0]}"
    return f"{key} is a key of {', '.join(owners)}; add one of them"


def _closest_keys(key, plain):
    """``did you mean ...?`` for the first part of the dotted ``key`` that the configuration
    ``plain`` (a plain mapping) lacks, among the keys of the section holding it (and, under
    ``controller.case_overrides``, the cases), or ``""``."""
    from ..controllers import case_names

    parts = str(key).split(".")
    node, depth = plain, 0
    while depth < len(parts) - 1 and isinstance(node, Mapping) and parts[depth] in node:
        node, depth = node[parts[depth]], depth + 1
    if not isinstance(node, Mapping):
        return ""
    where = ".".join(parts[:depth])
    known = set(map(str, node))
    if where == "controller.case_overrides":
        known |= set(case_names())
    rest = ".".join(parts[depth + 1 :])
    return did_you_mean(
        parts[depth], known, where + "." if where else "", "." + rest if rest else ""
    )


def _is_unknown_key(rule):
    return rule.startswith(("unknown key", "is not a key", "no such key"))


def _addable(override, cfg):
    """Whether Hydra's ``+`` would give a valid configuration for the value ``override`` that
    ``cfg`` (an OmegaConf config, the job's other overrides applied) has no key for: True,
    False, or the rule of the section's owner for that key (``is not a key of the msev law
    (...)``). Only under :data:`msev_cli.schema.ADDABLE`."""
    from omegaconf import OmegaConf

    from ..schema import ADDABLE, validate

    key = override.key_or_group
    if not key.startswith(tuple(section + "." for section in ADDABLE)):
        return False
    trial = cfg.copy()
    try:
        OmegaConf.update(trial, key, override.value(), merge=True, force_add=True)
        validate(OmegaConf.to_container(trial, resolve=True))
    except ConfigError as exc:
        if exc.key != key:
            return False
        return exc.rule if _is_unknown_key(exc.rule) else True
    except Exception:  # noqa: BLE001 - any other failure: no advice
        return False
    return True


def _unknown_key_rule(override, cfg):
    """The rule of a value override whose key ``cfg`` (OmegaConf) does not have, in struct mode."""
    from omegaconf import OmegaConf

    key = override.key_or_group
    addable = _addable(override, cfg)
    if addable is True:
        line = override.input_line.lstrip("+")
        return f"not in the defaults of this configuration; Hydra's + prefix adds it: +{line}"
    if isinstance(addable, str):
        return addable
    owners = _owners_rule(key)
    if owners:
        return owners
    hint = _closest_keys(key, OmegaConf.to_container(cfg, resolve=False))
    return f"no such key{'; ' + hint if hint else ''} ({KEYS_HELP})"


def _with_hint(exc, plain):
    """A ConfigError of an unknown key, from a section's owner, with the hint of its key: the
    group option that defines it, or the closest keys (unless the rule names them already)."""
    if not _is_unknown_key(exc.rule) or "did you mean" in exc.rule:
        return exc
    hint = _owners_rule(exc.key) or _closest_keys(exc.key, plain)
    return ConfigError(exc.key, exc.value, f"{exc.rule}; {hint}") if hint else exc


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
    hint = did_you_mean(value, options, f"{group}=")
    return (
        f"invalid config: {group}={value}: no such option in group '{group}' "
        f"(available: {', '.join(options)}){'; ' + hint if hint else ''}"
    )


def _composition_error(exc, overrides):
    """One line for a Hydra composition error, with the fix where Hydra's message implies one
    (a group outside the defaults list needs ``+``; one inside it must not have it)."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException):
        for item in overrides:
            group, _, value = item.lstrip("+~").partition("=")
            if "." not in group and (files(CONFIG_MODULE) / group).is_dir():
                options = group_options(group)
                if value not in options:
                    return _no_such_option(group, value, options)
    text = first_line(exc)
    outside = re.match(r"Could not override '([^']+)'\. No match in the defaults list", text)
    inside = re.match(r"Multiple values for ([^.\s]+)\.", text)
    for item in overrides:
        group = item.split("=", 1)[0].lstrip("+~")
        if outside and group == outside.group(1):
            return (f"invalid config: {item}: the group {group} is not in the defaults list; "
                    f"Hydra's + prefix adds it: +{item}")  # fmt: skip
        if inside and group == inside.group(1) and item.startswith("+"):
            return (f"invalid config: {item}: the group {group} is in the defaults list "
                    f"already; drop the +: {item.lstrip('+')}")  # fmt: skip
    return f"invalid config: {text}"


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


def _apply(cfg, override):
    """Apply the value ``override`` to ``cfg`` as Hydra does; False if ``cfg`` (in struct mode)
    has no such key. A ``+`` on a key that has a value is Hydra's error too, here one line."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    key, value = override.key_or_group, override.value()
    if override.is_add() and not isinstance(value, (dict, list)):
        if OmegaConf.select(cfg, key, throw_on_missing=False) is not None:
            line = override.input_line.lstrip("+")
            rule = f"is in the configuration already; drop the + ({line}), or replace it: ++{line}"
            raise ConfigError(key, value, rule)
    try:
        OmegaConf.update(cfg, key, value, merge=True,
                         force_add=override.is_add() or override.is_force_add())  # fmt: skip
    except OmegaConfBaseException:
        return False
    return True


def _job_configs(jobs, settings=()):
    """Yield (overrides, plain config or exception) for every job, composing as little as possible.

    Hydra composes in about 0.2 s. Jobs that differ only in plain values (``seed=3``, not a group
    choice such as ``plant=armax``) share one composition: the values are applied to a copy of it
    the way Hydra applies them (``OmegaConf.update`` with merge, in struct mode, so an unknown key
    is still an error: a ConfigError whose rule says what was probably meant, worked out with the
    job's other values applied).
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
                    unknown = [o for o in parsed
                               if o.input_line not in structural and not _apply(cfg, o)]  # fmt: skip
                    if unknown:
                        o = unknown[0]
                        raise ConfigError(o.key_or_group, o.value(), _unknown_key_rule(o, cfg))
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
            return str(_with_hint(exc, cfg))
    return None


def checked_config(overrides):
    """The validated configuration of one job, ``overrides`` checked as ``msev run`` checks
    them (:func:`prevalidate`): UsageError with its one line (exit status 2) otherwise, also for
    a sweep (``horizon=2,4``)."""
    from ..schema import validate

    overrides = list(overrides)
    problem = prevalidate(overrides)
    if problem is None and len(expand_overrides(overrides)) != 1:
        sweeps = [a for a in override_axes(overrides) if len(a) != 1]
        problem = f"invalid override: {sweeps[0][0].split('=')[0]}: one value, not a sweep"
    if problem:
        raise UsageError(problem)
    return validate(compose_config(overrides))
