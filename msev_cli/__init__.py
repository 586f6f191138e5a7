"""msev: the modified minimum state error variance (MSEV) self-tuning controller.

A reproduction of L. M. Mišković, Ž. M. Djurović and B. D. Kovačević, "Application of the minimum
state error variance approach to nonlinear system control", with a public airframe (Aerosonde UAV).

The pipeline, one module per stage::

    config -> plant + trajectory -> nominal control (eq. 31) -> closed loop (Fig. 1) -> log.h5 -> report

Everything below :mod:`msev_cli.cli` takes plain arguments and can be called from a notebook.
The Python API (:mod:`msev_cli.api`)::

    import msev_cli as msev

    result = msev.run(["horizon=20"])          # simulate, as `msev run horizon=20`, no file
    result.metrics                             # one row per case
    result.frame("adaptive")                   # a case as a DataFrame indexed by time
    log = msev.read_log("runs/x/log.h5")       # a log; log.metrics, log.frame("fixed")
    msev.report("runs/multirun/x")             # the report of a run or a sweep

One result type per layer: :class:`RunResult` is a run in memory (what :func:`run` returns), and
:class:`RunLog` a log on disk (what :func:`read_log` returns, and what the report reads).
"""

from importlib.metadata import PackageNotFoundError, version

from .lazy import lazy_namespace

try:
    __version__ = version("msev")
except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
    __version__ = "0.0.0+unknown"

# loaded when first used, so that `import msev_cli` stays cheap
_HOMES = {
    "RunResult": "simulate",
    "RunLog": "log",
    "compose": "api",
    "run": "api",
    "read_log": "log",
    "report": "report",
}

__all__, __getattr__, __dir__ = lazy_namespace(__name__, _HOMES, eager=("__version__",))
