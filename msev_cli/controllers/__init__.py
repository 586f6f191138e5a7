"""Controllers of the closed loop of Fig. 1: a registry of control laws behind one interface.

Every law implements :class:`~msev_cli.controllers.base.Controller` and declares itself in a
:class:`~msev_cli.controllers.base.Law` record (:mod:`msev_cli.controllers.registry`):

- :mod:`~msev_cli.controllers.msev`: the MSEV law (3b), cases ``adaptive``, ``fixed`` and
  ``open_loop``, on :mod:`~msev_cli.controllers.self_tuning`, the estimator and predictor that
  every model-based law shares.
"""

from .base import Case, Controller, Dataset, Law
from .registry import case, case_names, make_controller, validate

__all__ = [
    "Case",
    "Controller",
    "Dataset",
    "Law",
    "case",
    "case_names",
    "make_controller",
    "validate",
]
