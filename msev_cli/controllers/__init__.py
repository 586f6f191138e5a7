"""Controllers of the closed loop of Fig. 1: a registry of control laws behind one interface.

Every law implements :class:`~msev_cli.controllers.base.Controller` and declares itself in a
:class:`~msev_cli.controllers.base.Law` record (:mod:`msev_cli.controllers.registry`), its
search space for ``msev tune`` included (:class:`~msev_cli.controllers.base.Tuning`):

- :mod:`~msev_cli.controllers.msev`: the MSEV law (3b), cases ``adaptive``, ``fixed`` and
  ``open_loop``;
- :mod:`~msev_cli.controllers.lqg`: certainty-equivalence LQG, ``lqg`` and ``lqg_fixed``;
- :mod:`~msev_cli.controllers.gmv`: generalized minimum variance, ``gmv`` and ``gmv_fixed``, and
  minimum variance, ``mv``;
- :mod:`~msev_cli.controllers.pid`: a PID on the output error, ``pid``.

The model-based laws share :mod:`~msev_cli.controllers.self_tuning`: the estimator of eq. (12),
the predictor of eqs. (4)-(8), and the choice of the state the gain acts on.
"""

from .base import Case, Controller, Dataset, Law, Tuning
from .registry import case, case_names, make_controller, settings, validate

__all__ = [
    "Case",
    "Controller",
    "Dataset",
    "Law",
    "Tuning",
    "case",
    "case_names",
    "make_controller",
    "settings",
    "validate",
]
