"""The end of a sweep: the summary of failed jobs, and what is left when a sweep stops early."""

from __future__ import annotations

import sys

from hydra.experimental.callback import Callback

from ..errors import MsevError

__all__ = [
    "LAUNCHER_MODULES",
    "SweepSummary",
    "print_failures",
    "print_sweep",
    "sweep_failures",
    "sweep_stopped",
]

#: Set by :class:`SweepSummary` and read by ``msev run``: the sweep directory, and whether a job
#: of the last sweep failed.
state = {"sweep_failed": False, "sweep_dir": None}


def sweep_failures(paths):
    """(path, error) of every log of ``paths`` that is not complete."""
    from ..log import read_logs

    failures = []
    for path, entry in zip(paths, read_logs(paths, data=False, config=False), strict=True):
        if isinstance(entry, MsevError):
            failures.append((path, str(entry)))
        elif not entry.complete:
            failures.append((path, entry.attrs.get("error", "failed")))
    return failures


def print_failures(sweep_dir):
    """Print the failed jobs below ``sweep_dir``; return (number of logs, number failed)."""
    from ..log import find_logs

    try:
        logs = find_logs(sweep_dir)
    except MsevError:
        return 0, 0
    failures = sweep_failures(logs)
    report_failures(failures)
    return len(logs), len(failures)


def report_failures(failures, what="job(s) of the sweep"):
    """Print ``failures``, (path, error) pairs, on stderr under one line counting them."""
    if failures:
        print(f"msev: {len(failures)} {what} failed:", file=sys.stderr)
        for path, error in failures:
            print(f"  {path}: {error}", file=sys.stderr)


class SweepSummary(Callback):
    """Hydra callback: after a sweep, print its table and the failed jobs, and flag the exit code.

    It reads the logs of the sweep directory, so it works with every launcher (jobs in other
    processes included). It also notes the sweep directory for :func:`sweep_stopped`.
    """

    def on_multirun_start(self, config, **kwargs):
        state["sweep_dir"] = str(config.hydra.sweep.dir)

    def on_multirun_end(self, config, **kwargs):
        print_sweep(config.hydra.sweep.dir)
        _, failed = print_failures(config.hydra.sweep.dir)
        if failed:
            state["sweep_failed"] = True


def print_sweep(sweep_dir):
    """The sweep's table on stdout (see :mod:`msev_cli.cli.summary`)."""
    from pathlib import Path

    from ..log import find_logs
    from .summary import sweep_summary

    try:
        logs = find_logs(sweep_dir)
    except MsevError:
        return
    if logs:
        print(sweep_summary(logs, root=Path(sweep_dir)), flush=True)


# Launchers whose machinery raises when a job's process dies (SIGKILL, out of memory, a cancelled
# cluster job): the exception ends the whole sweep, and is reported by _sweep_stopped.
LAUNCHER_MODULES = ("joblib", "loky", "submitit", "concurrent.futures", "ray")


def sweep_stopped(reason, n_jobs):
    """Report a sweep that stopped before its end: the reason, the failures, what is left to run."""
    print(f"msev: the sweep stopped: {reason}", file=sys.stderr)
    sweep_dir = state.get("sweep_dir")
    if sweep_dir is None:
        return
    logs, failed = print_failures(sweep_dir)
    missing = max(n_jobs - logs, 0)
    print(
        f"msev: {logs - failed} of {n_jobs} job(s) complete, {failed} failed, {missing} without a "
        f"log; to run only those left: the same command with hydra.sweep.dir={sweep_dir} "
        "resume=true",
        file=sys.stderr,
    )
