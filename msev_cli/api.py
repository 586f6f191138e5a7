"""The Python API: run a simulation and read its results without the command line.

::

    import msev_cli as msev

    result = msev.run(["plant=armax", "model.order=2"])        # overrides, as for msev run
    result = msev.run(config=my_config)                          # or a configuration dict
    result.metrics                                               # one row per case
    result.frame("adaptive")                                     # a case as a DataFrame
    result = msev.run(log="runs/mine")                           # also writes runs/mine/log.h5
    log = msev.read_log("runs/mine/log.h5")                      # a log, with .frame(case) too

The overrides are composed with Hydra exactly as ``msev run`` composes them, and validated
before any work (:class:`~msev_cli.errors.ConfigError` names the key, the value and the rule).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["Result", "compose", "run"]


def compose(overrides=()):
    """The validated configuration (a plain dict) of ``overrides``, as ``msev run`` sees it."""
    from .cli.compose import compose_config
    from .schema import validate

    return validate(compose_config(list(overrides)))


class Result:
    """What :func:`run` returns: the run's cases, their metrics and their data.

    Attributes
    ----------
    config : dict
        The validated configuration.
    cases : list of str
        The case names, in the order run.
    status : str
        ``complete``, or ``failed`` when a case failed.
    path : pathlib.Path or None
        The log written, if :func:`run` was given ``log``.
    run : msev_cli.simulate.RunResult
        Everything, as the log stores it.
    """

    def __init__(self, run, path=None):
        self.run, self.path = run, path
        self.config = run.config
        self.cases = [c.name for c in run.cases]
        self.status = run.status

    def case(self, name):
        """The :class:`~msev_cli.simulate.CaseResult` of case ``name``."""
        for case in self.run.cases:
            if case.name == name:
                return case
        raise KeyError(f"no case {name!r}; cases: {', '.join(self.cases)}")

    def frame(self, name):
        """Case ``name`` as a DataFrame indexed by time (:func:`msev_cli.frames.case_frame`)."""
        from .frames import case_frame

        return case_frame(self.case(name).arrays, self.run.time)

    @property
    def metrics(self):
        """One row per case: status, the failed step, the metrics, and the Δu clips."""
        import pandas as pd

        rows = []
        for case in self.run.cases:
            rows.append({"case": case.name, "status": case.status,
                         "failed_step": case.failed_step, **case.metrics,
                         "du_clips": case.events.get("du_clips", 0)})  # fmt: skip
        return pd.DataFrame(rows).set_index("case")

    def __repr__(self):
        return f"Result(cases={self.cases}, status={self.status!r}, path={self.path})"


def run(overrides=(), *, config=None, log=None, progress=False):
    """Simulate one configuration; return a :class:`Result`.

    Parameters
    ----------
    overrides : sequence of str
        Hydra overrides, as for ``msev run`` (``["horizon=20", "plant=armax"]``).
    config : dict, optional
        A whole configuration instead (for example a modified :func:`compose` result); it is
        validated. ``overrides`` must then be empty.
    log : path-like, optional
        A directory: the log is also written there, as ``log.h5`` (``Result.path``).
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
    path = None
    if log is not None:
        path = Path(log) / LOG_NAME
        write_run_log(result, path, overrides)
    return Result(result, path)
