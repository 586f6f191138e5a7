"""Package namespaces whose names are imported from their submodules when first used (PEP 562),
so that importing a package (validating a configuration, say) loads none of its heavy modules."""

from __future__ import annotations

from importlib import import_module

__all__ = ["lazy_namespace"]


def lazy_namespace(package, homes, names):
    """The module-level ``(__getattr__, __dir__)`` of ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    homes : Mapping[str, str]
        Public name -> the submodule that defines it, relative to the package, without the dot.
    names : sequence of str
        The package's ``__all__``, which ``dir()`` lists.
    """

    def __getattr__(name):
        if name in homes:
            return getattr(import_module(f".{homes[name]}", package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(names)

    return __getattr__, __dir__
