"""The one way msev's package namespaces are written: a face whose names are imported from their
submodules when first used (PEP 562), so that importing a package (validating a configuration,
say) loads none of its heavy modules.

A package ``__init__`` lists each public name once, either as defined or imported in the face
itself (``eager``) or with the submodule that defines it (``homes``)::

    __all__, __getattr__, __dir__ = lazy_namespace(
        __name__, {"Aircraft": "aircraft.model"}, eager=("load", "validate")
    )
"""

from __future__ import annotations

from importlib import import_module

__all__ = ["lazy_namespace"]


def lazy_namespace(package, homes, eager=()):
    """The module-level ``(__all__, __getattr__, __dir__)`` of ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    homes : Mapping[str, str]
        Public name -> the submodule that defines it, relative to the package, without the
        leading dot (``"aircraft.model"``).
    eager : sequence of str
        Public names that the face defines or imports itself.

    Returns
    -------
    __all__ : list of str
        Every public name, sorted.
    __getattr__, __dir__ : callable
        The module's hooks: a name of ``homes`` is imported from its submodule when first asked
        for; ``dir()`` lists ``__all__``.
    """
    names = sorted({*eager, *homes})

    def __getattr__(name):
        if name in homes:
            return getattr(import_module(f".{homes[name]}", package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return list(names)

    return names, __getattr__, __dir__
