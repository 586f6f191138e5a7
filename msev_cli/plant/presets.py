"""The plant configurations shipped in ``conf/plant``: one loaded by its name, and the truth.

These read YAML files with OmegaConf and touch no Hydra global state, so a notebook can use them.
"""

from collections.abc import Mapping
from importlib import resources

from ..errors import ConfigError

__all__ = ["load_config", "truth_section"]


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
        # merged at the top, so that the plant's interpolations (${plant.aircraft}) resolve
        merged = OmegaConf.merge(base, OmegaConf.create({"plant": _nest(overrides)}))
        return OmegaConf.to_container(merged["plant"], resolve=True)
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
