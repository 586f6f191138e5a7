"""A run's and a sweep's output directories, and the end of a sweep.

- :class:`OutputDirectories`, a Hydra callback: before any work, a single run refuses a directory
  that already holds a log (unless ``resume=true`` or ``overwrite=true``) and takes its lock; a
  sweep refuses a sweep directory already used, and jobs that would share a directory;
- :func:`job_dirname`: a job directory's name (resolver ``msev_job_dir``), short on any sweep;
- :class:`SweepSummary`: the summary of failed jobs; :func:`sweep_stopped`: what is left when a
  sweep stops early.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import OmegaConf

from ..errors import MsevError

__all__ = [
    "LAUNCHER_MODULES",
    "JobDirectoryTaken",
    "OutputDirectories",
    "SweepSummary",
    "claim_job_dir",
    "claim_run_dir",
    "claim_sweep_dir",
    "job_dirname",
    "naming_override",
    "print_failures",
    "print_sweep",
    "release_job_dir",
    "release_locks",
    "sweep_failures",
    "sweep_stopped",
]

#: Set by :class:`SweepSummary` and read by ``msev run``: the sweep directory, and whether a job
#: of the last sweep failed.
state = {"sweep_failed": False, "sweep_dir": None}


# --------------------------------------------------------------------------------------------
# output directories: one msev process writes into a directory, and no log is replaced unasked

#: The lock file of a run's (or a sweep job's) directory: ``fcntl.flock`` by the msev process
#: that writes into it, for as long as it does. It holds that process's id.
LOCK_NAME = ".msev.lock"
#: The lock file of a sweep directory, held by the process that launches the sweep.
SWEEP_LOCK_NAME = ".msev-sweep.lock"
#: A job directory's name longer than this many bytes is a hash instead (a file name has at most
#: 255 bytes).
MAX_NAME_BYTES = 120
#: ``hydra.sweep.subdir`` of conf/config.yaml: the job's ``override_dirname`` through
#: :func:`job_dirname`.
DEFAULT_SUBDIR = "${msev_job_dir:${hydra.job.override_dirname}}"
#: The Hydra setting that lists the override keys left out of a job directory's name.
EXCLUDE_KEYS = "hydra.job.config.override_dirname.exclude_keys"

_locks: dict = {}  # the lock file's path -> the descriptor this process holds it by


class JobDirectoryTaken(MsevError):
    """A sweep job found its directory in use: by another process, or by another job's log."""


def job_dirname(name):
    """The directory name of a sweep job whose ``override_dirname`` is ``name`` (the overrides
    that name it, sorted, joined by commas): ``name`` itself, or when it is longer than
    :data:`MAX_NAME_BYTES` or holds a ``/``, ``job-`` and 12 hex digits of its SHA-256. The job's
    full overrides are in its ``.hydra/overrides.yaml`` and in its log either way."""
    name = str(name)
    if len(name.encode()) <= MAX_NAME_BYTES and "/" not in name:
        return name
    return "job-" + hashlib.sha256(name.encode()).hexdigest()[:12]


# resolved where Hydra names a job's directory: here, or in a launcher's worker, which imports
# this module with the task function
OmegaConf.register_new_resolver("msev_job_dir", job_dirname, replace=True)


def naming_override(args):
    """The override of Hydra's ``exclude_keys`` that names the jobs of the sweep ``args`` by the
    keys it sweeps only: the always excluded keys of conf/config.yaml, and every key that the
    command line sets to one value. None when nothing is swept on the command line (the jobs are
    named by all their overrides), or when ``args`` set ``exclude_keys`` themselves."""
    from importlib.resources import files

    from hydra.core.override_parser.overrides_parser import OverridesParser

    from ..schema import is_hydra_key
    from .compose import CONFIG_MODULE

    lines = [a for a in args if not a.startswith("-")]
    if any(a.split("=", 1)[0].lstrip("+~") == EXCLUDE_KEYS for a in lines):
        return None
    last = {}  # as Hydra's basic sweeper: the last override of a key wins
    for override in OverridesParser.create().parse_overrides(lines):
        if not is_hydra_key(override.key_or_group):
            last[override.get_key_element()] = override
    if not any(o.is_sweep_override() for o in last.values()):
        return None
    fixed = [o.key_or_group for o in last.values() if not o.is_sweep_override()]
    if not fixed:
        return None
    primary = OmegaConf.load(str(files(CONFIG_MODULE) / "config.yaml"))
    always = list(OmegaConf.select(primary, EXCLUDE_KEYS, default=[]))
    keys = list(dict.fromkeys([*always, *fixed]))
    return f"{EXCLUDE_KEYS}=[{','.join(repr(str(k)) for k in keys)}]"


def _refuse(message):
    """``msev: message`` on stderr, and exit with code 2."""
    print(f"msev: {message}", file=sys.stderr)
    raise SystemExit(2)


def _flag(config, key):
    return config.get(key) is True


def _run_logs(directory):
    """The logs that a run into ``directory`` would replace or mix with: its ``log.h5``, and the
    Monte Carlo seeds' ``seed=<s>/log.h5``."""
    from ..log import LOG_NAME

    directory = Path(directory)
    top = [directory / LOG_NAME] if (directory / LOG_NAME).is_file() else []
    return top + sorted(p for p in directory.glob(f"seed=*/{LOG_NAME}") if p.is_file())


def _lock(directory, name=LOCK_NAME):
    """Take the lock ``directory/name`` (both created if need be) for this process, held until
    :func:`_unlock`; return None, or the id of the process that holds it (``"?"`` if unknown)."""
    import fcntl

    path = Path(directory).absolute() / name
    if str(path) in _locks:
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 32).decode(errors="replace").strip()
        os.close(fd)
        return holder or "?"
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    _locks[str(path)] = fd
    return None


def _unlock(directory, name=LOCK_NAME):
    fd = _locks.pop(str(Path(directory).absolute() / name), None)
    if fd is not None:
        os.close(fd)


def release_locks():
    """Release every lock this process holds (the end of ``msev run``)."""
    while _locks:
        os.close(_locks.popitem()[1])


def _logs_text(logs):
    more = f" and {len(logs) - 1} more" if len(logs) > 1 else ""
    return f"{'a log' if len(logs) == 1 else f'{len(logs)} logs'} ({logs[0]}{more})"


def claim_run_dir(directory, *, resume=False, overwrite=False, key="hydra.run.dir"):
    """Before a single run writes into ``directory``: refuse (exit 2, one line) when it holds a
    log and neither ``resume`` nor ``overwrite`` is set, or when another msev process writes into
    it; else take its lock for this run. With ``overwrite`` (and not ``resume``), delete the logs
    it holds, so that none of them mixes with the new ones. ``key``: the setting that chooses the
    directory (``--out`` for ``msev rerun``, which has no ``resume``)."""
    allowed = resume or overwrite
    held = _run_logs(directory)
    if held and not allowed:
        _refuse(_run_dir_held(directory, held, key))
    holder = _lock(directory)
    if holder is not None:
        _refuse(f"{directory}: another msev process (pid {holder}) is writing into it; wait "
                f"for it to end, or choose another {key}")  # fmt: skip
    held = _run_logs(directory)  # again under the lock: a run may have ended in between
    if held and not allowed:
        _unlock(directory)
        _refuse(_run_dir_held(directory, held, key))
    if overwrite and not resume:
        for path in held:
            path.unlink()
            if path.parent != Path(directory) and not any(path.parent.iterdir()):
                path.parent.rmdir()  # a Monte Carlo seed's directory, now empty


def _run_dir_held(directory, logs, key):
    if key == "hydra.run.dir":
        ways = "resume=true skips a complete run of the same config, overwrite=true replaces it"
    else:
        ways = "--overwrite replaces it"
    return f"{directory} already holds {_logs_text(logs)}; {ways}, or choose another {key}"


def claim_job_dir(directory, *, resume=False):
    """Before a sweep job writes into ``directory``, take its lock; raise
    :class:`JobDirectoryTaken` when another process holds it or, unless ``resume``, when it
    already holds a log: the sweep directory held none when the sweep started, so another job of
    this sweep wrote it (a ``hydra.sweep.subdir`` that names two jobs alike)."""
    holder = _lock(directory)
    if holder is not None:
        raise JobDirectoryTaken(f"{directory}: another msev process (pid {holder}) is writing "
                                "into this job's directory")  # fmt: skip
    held = [] if resume else _run_logs(directory)
    if held:
        _unlock(directory)
        raise JobDirectoryTaken(f"{directory}: this job's directory already holds the log of "
                                "another job of this sweep; hydra.sweep.subdir must give every "
                                "job its own directory")  # fmt: skip


def release_job_dir(directory):
    """The end of a sweep job: release the lock of its directory."""
    _unlock(directory)


def _sweep_axes(config):
    """The sweep's axes as Hydra's basic sweeper makes them: per override key, a list of
    (override line, key) for its values; None for another sweeper, or overrides that it would
    refuse itself."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    sweeper = config.hydra.sweeper
    if not str(sweeper.get("_target_", "")).endswith(".BasicSweeper"):
        return None
    params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
    axes = {}  # the last override of a key wins, as in BasicSweeper.split_arguments
    try:
        for o in OverridesParser.create().parse_overrides([*params, *config.hydra.overrides.task]):
            key = o.get_key_element()
            values = (list(o.sweep_string_iterator()) if o.is_sweep_override()
                      else [o.get_value_element_as_str()])  # fmt: skip
            axes[key] = [(f"{key}={v}", o.key_or_group) for v in values]
    except Exception:  # noqa: BLE001 - Hydra reports what it cannot sweep
        return None
    return list(axes.values())


def _job_clash(config):
    """One line naming a job that the sweep would run twice, or two jobs whose directories would
    have one name; None when every job has its own."""
    axes = _sweep_axes(config)
    if axes is None:
        return None
    swept = [i for i, values in enumerate(axes) if len(values) > 1]

    def label(job):  # a job by the keys swept
        return " ".join(job[i][0] for i in swept)

    subdir = OmegaConf.to_container(config.hydra.sweep, resolve=False).get("subdir")
    naming = config.hydra.job.config.override_dirname
    exclude = set(naming.exclude_keys)
    seen, dirs = set(), {}
    for job in itertools.product(*axes):
        lines = tuple(sorted(line for line, _ in job))
        if lines in seen:
            return (f"the sweep has the job {label(job)} twice: give each job its own values "
                    "(one directory would hold only one of their logs)")  # fmt: skip
        seen.add(lines)
        if subdir != DEFAULT_SUBDIR:
            continue  # a subdir of the user's own: each job checks its directory as it starts
        kept = sorted(line for line, key in job if key not in exclude)
        name = job_dirname(naming.item_sep.join(kept).replace("=", naming.kv_sep))
        other = dirs.setdefault(name, job)
        if other is not job:
            left = sorted(
                {key for (a, key), (b, _) in zip(other, job, strict=True) if a != b} & exclude
            )
            where = f"the directory {name}" if name else "the sweep directory itself"
            why = f", whose name leaves out {', '.join(left)}" if left else ""
            return (f"the jobs {label(other)} and {label(job)} would share {where}{why}: sweep "
                    "only keys that change the results, or set hydra.sweep.subdir")  # fmt: skip
    return None


def _sweep_dir_held(sweep_dir):
    """What in ``sweep_dir`` says that a sweep ran into it (its multirun.yaml, logs), or None."""
    from ..log import LOG_NAME

    marks = ["multirun.yaml"] if (sweep_dir / "multirun.yaml").is_file() else []
    logs = sum(1 for _ in sweep_dir.rglob(LOG_NAME)) if sweep_dir.is_dir() else 0
    if logs:
        marks.append("a log" if logs == 1 else f"{logs} logs")
    return " and ".join(marks) or None


def claim_sweep_dir(config):
    """Before a sweep: refuse (exit 2, one line) jobs that would share a directory, a sweep
    directory that an earlier sweep used (unless ``resume``), or one that another sweep is
    running into; else take the sweep directory's lock for this sweep."""
    problem = _job_clash(config)
    if problem:
        _refuse(problem)
    sweep_dir = Path(str(config.hydra.sweep.dir))
    resume = _flag(config, "resume")
    held = None if resume else _sweep_dir_held(sweep_dir)
    if held:
        _refuse(_sweep_held_text(sweep_dir, held))
    holder = _lock(sweep_dir, SWEEP_LOCK_NAME)
    if holder is not None:
        _refuse(f"{sweep_dir}: another msev sweep (pid {holder}) is running into it; wait for it "
                "to end, or choose another hydra.sweep.dir")  # fmt: skip
    held = None if resume else _sweep_dir_held(sweep_dir)
    if held:
        _unlock(sweep_dir, SWEEP_LOCK_NAME)
        _refuse(_sweep_held_text(sweep_dir, held))


def _sweep_held_text(sweep_dir, held):
    return (
        f"{sweep_dir} already holds a sweep ({held}); resume=true runs only its jobs "
        "without a complete log, or choose another hydra.sweep.dir"
    )


def _guarded(check):
    """Run ``check``; any error in it stops msev with one line (Hydra would only warn of an
    exception in a callback, and run on)."""
    try:
        check()
    except SystemExit:
        raise
    except Exception as exc:  # noqa: BLE001 - a check that cannot decide refuses
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        _refuse(f"cannot check the output directory: {text}")


class OutputDirectories(Callback):
    """Hydra callback: a run or a sweep claims its output directory before Hydra writes into it
    (:func:`claim_run_dir`, :func:`claim_sweep_dir`), and releases it at the end."""

    def on_run_start(self, config, **kwargs):
        directory = Path(str(config.hydra.run.dir))
        _guarded(lambda: claim_run_dir(directory, resume=_flag(config, "resume"),
                                       overwrite=_flag(config, "overwrite")))  # fmt: skip

    def on_run_end(self, config, **kwargs):
        _unlock(Path(str(config.hydra.run.dir)))

    def on_multirun_start(self, config, **kwargs):
        _guarded(lambda: claim_sweep_dir(config))

    def on_multirun_end(self, config, **kwargs):
        _unlock(Path(str(config.hydra.sweep.dir)), SWEEP_LOCK_NAME)


# --------------------------------------------------------------------------------------------
# the end of a sweep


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
