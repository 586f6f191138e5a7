"""The ``msev`` command line: ``msev run`` (a Hydra application), ``msev report``, ``msev rerun``.

This is the only module that touches Hydra's global state. ``run`` composes and validates every
configuration it is asked for (every job of a sweep) before any work starts, then hands over to
Hydra, whose task function calls the plain :func:`msev_cli.simulate.execute`.
"""

from __future__ import annotations

import argparse
import itertools
import logging
import os
import sys
from importlib.resources import files

# One BLAS thread per process: msev's matrices are small (at most 12 x 12), where threaded BLAS
# only adds overhead, and sweeps get their parallelism from one process per job. Set before numpy
# is imported; an explicit setting in the environment wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from . import __version__  # noqa: E402 - after the BLAS thread settings
from .errors import ConfigError, MsevError  # noqa: E402

CONFIG_MODULE = "msev_cli.conf"
log = logging.getLogger("msev")

TOP_HELP = f"""msev {__version__}: the modified minimum state error variance (MSEV) self-tuning
controller of Miskovic, Djurovic and Kovacevic, reproduced on a nonlinear 6-DOF aircraft.

usage: msev COMMAND [ARGS]

commands:
  run [-m] [KEY=VALUE ...]   simulate and write runs/<timestamp>/log.h5 (a Hydra app; -m sweeps)
  report PATH [--out DIR]    turn logs (a log.h5, a run dir, or a sweep dir) into tables and figures
  rerun PATH [--out DIR]     repeat a logged run exactly from the config stored in its log

examples:
  msev run                                   # the paper's default experiment
  msev run horizon=4 noise.var=50
  msev run -m horizon=2,4,20 model.order=2,3,4
  msev report runs/

Run 'msev run --help', 'msev report --help' or 'msev rerun --help' for more."""

_state = {"sweep_failed": False}


def _fail(message, code=2):
    print(f"msev: {message}", file=sys.stderr)
    return code


# --------------------------------------------------------------------------------------------
# msev run


def _group_options(group):
    root = files(CONFIG_MODULE) / group
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def _override_axes(args, hydra=False):
    """The overrides of ``args`` as sweep axes: one list of ``key=value`` lines per override (one
    line unless it sweeps), for msev's keys, or with ``hydra=True`` for Hydra's own."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from .schema import is_hydra_key

    axes = []
    for override in OverridesParser.create().parse_overrides(args):
        key = override.get_key_element()
        if is_hydra_key(key) != hydra:
            continue
        if override.is_sweep_override():
            axes.append([f"{key}={v}" for v in override.sweep_string_iterator()])
        else:
            axes.append([override.input_line])
    return axes


def _expand_overrides(args):
    """All jobs' override lists for ``args`` (the cartesian product of sweeps), hydra.* excluded."""
    return [list(combo) for combo in itertools.product(*_override_axes(args))]


def compose_config(overrides=()):
    """Compose the configuration for ``overrides`` as a plain dict (no Hydra objects).

    Usable from a notebook: ``validate(compose_config(["plant=armax", "model.order=2"]))``.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            cfg = compose(config_name="config", overrides=list(overrides))
            return OmegaConf.to_container(cfg, resolve=True)
    finally:
        GlobalHydra.instance().clear()


def _first_line(exc):
    """The first line of an exception's message, or its type's name when it has none."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _no_such_option(group, value, options):
    return (
        f"invalid config: {group}={value}: no such option in group '{group}' "
        f"(available: {', '.join(options)})"
    )


def _composition_error(exc, overrides):
    """One line for a Hydra composition error."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException):
        for item in overrides:
            group, _, value = item.lstrip("+~").partition("=")
            if "." not in group and (files(CONFIG_MODULE) / group).is_dir():
                options = _group_options(group)
                if value not in options:
                    return _no_such_option(group, value, options)
    return f"invalid config: {_first_line(exc)}"


def _hydra_config_problem(args):
    """One line for a ``hydra/...`` choice or a ``hydra.*`` value that Hydra would refuse, or None.

    :func:`prevalidate` checks the jobs' own configuration without Hydra's section. This composes
    that section once with the ``hydra`` overrides (once per value of a sweep over them), so that
    ``hydra/launcher=jobllib`` or ``hydra.launcher.n_jobs=two`` also stops with one line.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException, MissingConfigException
    from omegaconf.errors import OmegaConfBaseException

    axes = _override_axes(args, hydra=True)
    if not axes:
        return None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            loader = GlobalHydra.instance().config_loader()
            for lines in itertools.product(*axes):
                lines = list(lines)
                try:
                    compose(config_name="config", overrides=lines, return_hydra_config=True)
                except MissingConfigException:
                    for line in lines:
                        group, _, value = line.lstrip("+~").partition("=")
                        options = loader.get_group_options(group) if "/" in group else []
                        if "/" in group and value not in options:
                            return _no_such_option(group, value, options)
                    raise
                except (HydraException, OmegaConfBaseException) as exc:
                    parts = [_first_line(exc).rstrip(".")]
                    if exc.__cause__ is not None and str(exc.__cause__).strip():
                        parts.append(_first_line(exc.__cause__))
                    return "invalid config: " + ": ".join(parts)
    finally:
        GlobalHydra.instance().clear()
    return None


def _is_group(key):
    return (files(CONFIG_MODULE) / key.lstrip("+~")).is_dir()


def _job_configs(jobs):
    """Yield (overrides, plain config or exception) for every job, composing as little as possible.

    Hydra composes in about 0.2 s. Jobs that differ only in plain values (``seed=3``, not a group
    choice such as ``plant=armax``) share one composition: the values are applied to a copy of it
    the way Hydra applies them (``OmegaConf.update`` with merge, in struct mode, so an unknown key
    is still an error).
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    parser = OverridesParser.create()
    composed = {}
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            for overrides in jobs:
                try:
                    parsed = parser.parse_overrides(overrides)
                    structural = [
                        o.input_line for o in parsed if o.is_delete() or _is_group(o.key_or_group)
                    ]
                    base_key = tuple(structural)
                    if base_key not in composed:
                        composed[base_key] = compose(config_name="config", overrides=structural)
                    cfg = composed[base_key].copy()
                    for o in parsed:
                        if o.input_line in structural:
                            continue
                        try:
                            OmegaConf.update(
                                cfg, o.key_or_group, o.value(), merge=True, force_add=o.is_add()
                            )
                        except OmegaConfBaseException:
                            rule = "no such key in the configuration (msev run --help lists them)"
                            raise ConfigError(o.key_or_group, o.value(), rule) from None
                    yield overrides, OmegaConf.to_container(cfg, resolve=True)
                except (ConfigError, HydraException, OmegaConfBaseException) as exc:
                    yield overrides, exc
    finally:
        GlobalHydra.instance().clear()


def prevalidate(args):
    """Compose and validate every job of ``args``; return the first error line, or None."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from .schema import validate

    try:
        jobs = _expand_overrides(args)
        problem = _hydra_config_problem(args)
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        return f"invalid override: {_first_line(exc)}"
    if problem:
        return problem
    for overrides, cfg in _job_configs(jobs):
        if isinstance(cfg, ConfigError):
            return str(cfg)
        if isinstance(cfg, Exception):
            return _composition_error(cfg, overrides)
        try:
            validate(cfg)
        except ConfigError as exc:
            return str(exc)
    return None


def _task(cfg):
    """Hydra task function: validate, simulate, write the log. One line of outcome."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from .schema import validate
    from .simulate import execute

    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    plain = OmegaConf.to_container(cfg, resolve=True)
    try:
        config = validate(plain)
    except ConfigError as exc:
        print(f"msev: {exc}", file=sys.stderr)
        if multirun:
            # a job that the up-front check could not see (e.g. from a sweeper config): record it
            from pathlib import Path

            from .log import LOG_NAME, write_failed_log

            path = Path(hc.runtime.output_dir) / LOG_NAME
            write_failed_log(path, plain, str(exc), overrides=hc.overrides.task)
            return "failed"
        sys.exit(2)
    progress = config["progress"] and sys.stderr.isatty()
    overrides = list(hc.overrides.task)
    # the keys left out of a job's directory name do not change its results either
    ignore = set(hc.job.config.override_dirname.exclude_keys)
    if config.get("resume") and _complete_log_exists(hc.runtime.output_dir, config, ignore):
        log.info("msev: skipped %s: a complete log with this config exists", hc.runtime.output_dir)
        return "complete"
    path, status, error = execute(config, hc.runtime.output_dir, progress, overrides)
    if status == "complete":
        log.info("msev: wrote %s", path)
    else:
        log.error("msev: run failed (%s); log written to %s", error, path)
        if not multirun:
            sys.exit(1)
    return status


def _complete_log_exists(out_dir, config, ignore=("resume",)):
    """True when ``out_dir/log.h5`` is a complete log of the same configuration, keys in
    ``ignore`` (``resume``, ``progress``, ``cache_dir``: they do not change results) aside."""
    from pathlib import Path

    from .log import LOG_NAME, read_log

    path = Path(out_dir) / LOG_NAME
    if not path.is_file():
        return False
    try:
        old = read_log(path, data=False)
    except MsevError:
        return False
    mine = {k: v for k, v in config.items() if k not in ignore}
    theirs = {k: v for k, v in old.config.items() if k not in ignore}
    return old.complete and mine == theirs


def sweep_failures(paths):
    """(path, error) of every log of ``paths`` that is not complete."""
    from .log import read_log

    failures = []
    for path in paths:
        try:
            entry = read_log(path, data=False)
        except MsevError as exc:
            failures.append((path, str(exc)))
            continue
        if not entry.complete:
            failures.append((path, entry.attrs.get("error", "failed")))
    return failures


try:
    from hydra.experimental.callback import Callback as _HydraCallback
except ImportError:  # pragma: no cover - hydra is a dependency
    _HydraCallback = object


def _print_failures(sweep_dir):
    """Print the failed jobs below ``sweep_dir``; return (number of logs, number failed)."""
    from .log import find_logs

    try:
        logs = find_logs(sweep_dir)
    except MsevError:
        return 0, 0
    failures = sweep_failures(logs)
    if failures:
        print(f"msev: {len(failures)} job(s) of the sweep failed:", file=sys.stderr)
        for path, error in failures:
            print(f"  {path}: {error}", file=sys.stderr)
    return len(logs), len(failures)


class SweepSummary(_HydraCallback):
    """Hydra callback: after a sweep, print a summary of the failed jobs and flag the exit code.

    It reads the logs of the sweep directory, so it works with every launcher (jobs in other
    processes included). It also notes the sweep directory for :func:`_sweep_stopped`.
    """

    def on_multirun_start(self, config, **kwargs):
        _state["sweep_dir"] = str(config.hydra.sweep.dir)

    def on_multirun_end(self, config, **kwargs):
        _, failed = _print_failures(config.hydra.sweep.dir)
        if failed:
            _state["sweep_failed"] = True


# Launchers whose machinery raises when a job's process dies (SIGKILL, out of memory, a cancelled
# cluster job): the exception ends the whole sweep, and is reported by _sweep_stopped.
_LAUNCHER_MODULES = ("joblib", "loky", "submitit", "concurrent.futures")


def _sweep_stopped(reason, n_jobs):
    """Report a sweep that stopped before its end: the reason, the failures, what is left to run."""
    print(f"msev: the sweep stopped: {reason}", file=sys.stderr)
    sweep_dir = _state.get("sweep_dir")
    if sweep_dir is None:
        return
    logs, failed = _print_failures(sweep_dir)
    missing = max(n_jobs - logs, 0)
    print(
        f"msev: {logs - failed} of {n_jobs} job(s) complete, {failed} failed, {missing} without a "
        f"log; to run only those left: the same command with hydra.sweep.dir={sweep_dir} "
        "resume=true",
        file=sys.stderr,
    )


def _hydra_app():
    import hydra

    return hydra.main(
        version_base="1.3", config_path="pkg://" + CONFIG_MODULE, config_name="config"
    )(_task)


def _output_dir_problem(args):
    """A one-line problem with the output directory that Hydra would create, or None."""
    from pathlib import Path

    multirun = "-m" in args or "--multirun" in args
    key = "hydra.sweep.dir=" if multirun else "hydra.run.dir="
    target = next((a[len(key) :] for a in args if a.startswith(key)), "runs")
    path = Path(target).absolute()
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        return f"output directory {target}: cannot be created ({probe} is not a writable directory)"
    return None


def _skip_sweeper_recomposition():
    """Stop Hydra's basic sweeper from composing every job a second time in this process.

    Before it launches a batch, ``BasicSweeper.sweep`` composes every job's configuration to
    catch composition errors early (``validate_batch_is_legal``; Hydra's comment there: "This can
    be a bit slow for large jobs"). :func:`prevalidate` has already composed and validated every
    job, once per group choice, so the second pass only costs time: 0.19 s a job, serial, before
    the first job starts (a sequential sweep of 100 short jobs: 47.4 s with it, 30.6 s without).
    Launchers still compose each job themselves. Called only after :func:`prevalidate` has
    passed, in this process only; other sweepers are not touched.
    """
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    BasicSweeper.validate_batch_is_legal = lambda self, batch: None


def cmd_run(args):
    passthrough = {"--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--resolve"}
    overrides = [a for a in args if not a.startswith("-")]
    multirun = "-m" in args or "--multirun" in args
    shown = {"--cfg", "-c", "--info", "-i"}.intersection(args)
    if multirun and shown:
        return _fail(
            f"-m cannot be combined with {sorted(shown)[0]}: Hydra runs one mode at a time"
        )
    if not passthrough.intersection(args):
        error = prevalidate(overrides) or _output_dir_problem(args)
        if error:
            return _fail(error.removeprefix("msev: "))
        _skip_sweeper_recomposition()
    sys.argv = ["msev run", *args]
    _state.update(sweep_failed=False, sweep_dir=None)
    if not multirun or os.environ.get("HYDRA_FULL_ERROR"):
        _hydra_app()()
        return 1 if _state["sweep_failed"] else 0
    # Let an exception of the launcher reach this function instead of Hydra's traceback printer.
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        _hydra_app()()
    except KeyboardInterrupt:
        _sweep_stopped("interrupted", len(_expand_overrides(overrides)))
        return 130
    except Exception as exc:
        if not type(exc).__module__.startswith(_LAUNCHER_MODULES):
            raise
        _sweep_stopped(_first_line(exc), len(_expand_overrides(overrides)))
        return 1
    finally:
        del os.environ["HYDRA_FULL_ERROR"]
    return 1 if _state["sweep_failed"] else 0


# --------------------------------------------------------------------------------------------
# msev report


def report_parser():
    parser = argparse.ArgumentParser(
        prog="msev report",
        description=(
            "Turn msev logs into the paper's figures 3-17, tables (CSV, Markdown, LaTeX), sweep "
            "figures and an index.html. PATH is a log.h5, a run directory, or a folder searched "
            "recursively for log.h5 files (a sweep). Reads logs only; never re-simulates. A "
            "figure that no log provides is skipped with a line naming the run it needs; failed "
            "or unreadable runs are listed in the report. See docs/report.md."
        ),
        epilog=(
            "examples:\n  msev report runs/2026-12-13_10-00-00\n  msev report runs/multirun"
            "\n  msev report runs/paper --format png,pdf --out paper-figures"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("path", metavar="PATH", help="log.h5, run directory or sweep directory")
    parser.add_argument(
        "--out", metavar="DIR", help="output directory (default: PATH/report/, or the log's "
        "directory/report/ for a log file)"
    )  # fmt: skip
    parser.add_argument(
        "--format", default="png", metavar="FMT[,FMT]",
        help="figure formats, comma-separated, among png, pdf, svg (default: png)",
    )  # fmt: skip
    return parser


def cmd_report(args):
    from .report import report

    opts = report_parser().parse_args(args)
    return report(opts.path, out=opts.out, formats=opts.format)


# --------------------------------------------------------------------------------------------
# msev rerun


def rerun_parser():
    parser = argparse.ArgumentParser(
        prog="msev rerun",
        description=(
            "Repeat a logged run exactly from the configuration stored in its log. The new log "
            "goes to --out (default: <run dir>-rerun). With the same msev version the datasets "
            "are bitwise identical."
        ),
        epilog="example:\n  msev rerun runs/multirun/2026-12-13_10-00-00/horizon=4,seed=3",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("path", metavar="PATH", help="a log.h5 or the run directory holding it")
    parser.add_argument("--out", metavar="DIR", help="output directory (default: PATH-rerun)")
    return parser


def cmd_rerun(args):
    from pathlib import Path

    from .log import find_logs, read_log
    from .schema import validate
    from .simulate import execute

    opts = rerun_parser().parse_args(args)
    paths = find_logs(opts.path)
    if len(paths) != 1:
        return _fail(f"{opts.path}: expected one log, found {len(paths)}")
    old = read_log(paths[0], data=False)
    if old.attrs.get("msev_version") != __version__:
        print(
            f"msev: warning: the log was written by msev {old.attrs.get('msev_version')}, "
            f"this is {__version__}; results may differ",
            file=sys.stderr,
        )
    try:
        config = validate(old.config)
    except ConfigError as exc:
        return _fail(f"{paths[0]}: stored {exc}")
    out = Path(opts.out) if opts.out else paths[0].parent.with_name(paths[0].parent.name + "-rerun")
    overrides = list(old.attrs.get("overrides", []))
    path, status, error = execute(config, out, sys.stderr.isatty(), overrides)
    print(f"msev: wrote {path} ({status}{': ' + error if error else ''})", file=sys.stderr)
    return 0 if status == "complete" else 1


# --------------------------------------------------------------------------------------------


def main(argv=None):
    """Entry point of the ``msev`` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(TOP_HELP)
        return 0
    if argv[0] in ("-V", "--version"):
        print(f"msev {__version__}")
        return 0
    command, rest = argv[0], argv[1:]
    commands = {"run": cmd_run, "report": cmd_report, "rerun": cmd_rerun}
    if command not in commands:
        return _fail(f"unknown command {command!r}; commands: {', '.join(commands)} (msev --help)")
    try:
        return commands[command](rest)
    except MsevError as exc:
        return _fail(str(exc), code=1)
    except KeyboardInterrupt:
        return _fail("interrupted", code=130)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


def console_main():
    """Console-script wrapper: exit with :func:`main`'s return code."""
    sys.exit(main())
