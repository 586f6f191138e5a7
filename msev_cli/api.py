"""The Python API: run a simulation and read its results without the command line.

::

    import msev_cli as msev

    result = msev.run(["plant=armax", "model.order=2"])        # overrides, as for msev run
    result = msev.run(config=my_config)                          # or a configuration dict
    result.metrics                                               # one row per case
    result.frame("adaptive")                                     # a case as a DataFrame
    result = msev.run(log="runs/mine")                           # also writes runs/mine/log.h5
    log = msev.read_log("runs/mine/log.h5")                      # the log: .metrics, .frame(case)

A run in memory is a :class:`~msev_cli.simulate.RunResult`, a log read from disk a
:class:`~msev_cli.log.RunLog`; both have ``cases``, ``metrics`` and ``frame(case)``
(:class:`~msev_cli.frames.CaseTables`).

The overrides are composed with Hydra exactly as ``msev run`` composes them, and validated
before any work (:class:`~msev_cli.errors.ConfigError` names the key, the value and the rule).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["compose", "run"]


def compose(overrides=()):
    """The validated configuration (a plain dict) of ``overrides``, as ``msev run`` sees it."""
    from .cli.compose import compose_config
    from .schema import validate

    return validate(compose_config(list(overrides)))


def run(overrides=(), *, config=None, log=None, progress=False):
    """Simulate one configuration; return its :class:`~msev_cli.simulate.RunResult`.

    Parameters
    ----------
    overrides : sequence of str
        Hydra overrides, as for ``msev run`` (``["horizon=20", "plant=armax"]``).
    config : dict, optional
        A whole configuration instead (for example a modified :func:`compose` result); it is
        validated. ``overrides`` must then be empty.
    log : path-like, optional
        A directory: the log is also written there, as ``log.h5`` (``RunResult.path``).
    progress : bool
        Progress bars on stderr.
    """
    from .log import LOG_NAME
    from .schema import validate
    from .simulate import run as simulate
    from .simulate import write_run_log

    if config is not None and list(overrides):
        raise ValueError("give either overrides or config, not both")
    cfg = validate(config) if config is not None else compose(overrides)
    result = simulate(cfg, progress=progress)
    if log is not None:
        write_run_log(result, Path(log) / LOG_NAME, overrides)
    return result
