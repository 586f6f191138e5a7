"""Monte Carlo: many seeds of one experiment in one job, on warm worker processes.

``msev run montecarlo.seeds=1000`` runs the seeds ``seed``, ``seed + 1``, … of the configured
experiment and writes one log per seed, ``<run dir>/seed=<s>/log.h5``: the layout of a sweep over
``seed``, so that ``msev report``, ``resume=true``, the failure summary and ``msev rerun`` work on
it as on a sweep. Every seed's log is the log that ``msev run seed=<s>`` (with the same other
overrides) writes: the same configuration and bitwise the same datasets.

Where the time goes instead (docs/benchmarks.md measures it against ``msev run -m seed=...
hydra/launcher=joblib``):

- this process runs the first seed itself, which imports and loads every compiled kernel and
  prepares the experiment (the aircraft and its trim, the nominal control, the prior model, the
  linearisation: from the cache, or computed once); then it forks the workers, which start with
  all of it;
- a worker runs seed after seed, paying no start-up, no configuration composition and no
  preparation per seed (:func:`msev_cli.plant.aircraft.loop.prepare` keeps what it prepared for
  the process);
- the open loop's flight, the same for every seed when there is neither turbulence nor
  excitation, is integrated once per process and reused step by step, wherever the state and the
  input are bitwise those already integrated (:class:`~msev_cli.plant.aircraft.loop.AircraftLoopPlant`);
- every case of the aircraft (calm air or turbulence) and of the ARMAX plant runs in the loop
  compiled whole (:mod:`msev_cli.compiled_loop`, bitwise the Python loop of a single run, without
  its wall time per step);
- ``log=light`` keeps only the metrics and the series of the report's figures.

A seed that fails is recorded as failed, like any run, and the others go on.

Where the seeds run, ``montecarlo.backend``:

- ``fork`` (the default): ``montecarlo.jobs`` workers forked from this process after its first
  seed, on this machine;
- ``ray``: Ray tasks, on the cluster of ``montecarlo.ray_address`` or ``RAY_ADDRESS``, or on a local
  instance started for the run. A Ray worker is a process of its own: it pays the start-up and the
  preparation once (its first chunk), then keeps them for the chunks after. Each task calls the
  same :func:`_run_chunk` as a forked worker, in the driver's working directory and with its
  BLAS thread settings and its command line, so that every seed's log is bitwise the one the
  fork backend writes (the wall times per step aside, as between any two runs). The run's
  directory and ``cache_dir`` must be reachable by every worker at the same path (a shared
  filesystem on a cluster; docs/sweeps.md).

Both cut the seeds after the first into chunks (:func:`chunks`) that the workers take as they
become free, and stream the results back as the chunks finish.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from .errors import MsevError

__all__ = ["SeedsStopped", "chunks", "ray_init_args", "run_seeds", "seed_config", "seed_dir"]

#: The keys that a seed's log does not depend on, aside for ``resume=true`` (those that
#: conf/config.yaml leaves out of job directory names, the ``montecarlo`` keys aside).
IGNORED = ("resume", "overwrite", "progress", "cache_dir")

#: The most seeds in one chunk: few round trips to the workers while many seeds are left (a
#: chunk costs ~1 ms with fork and a few ms with Ray, docs/sweeps.md), short enough that the
#: chunks stay many; :func:`chunks` cuts smaller ones towards the end.
LARGEST_CHUNK = 8

#: Ray: how often a chunk whose worker died (killed, out of memory, its node lost) is run again
#: before the run stops; Ray's own default. A chunk run again writes the same logs.
RAY_RETRIES = 3

#: Ray: the object store of a local instance, bytes (a task passes a configuration and returns a
#: few numbers per seed; Ray's default would take 30 % of the memory).
RAY_OBJECT_STORE = 100_000_000


class SeedsStopped(MsevError):
    """A Monte Carlo run stopped before its seeds were done: Ray could not be started or reached,
    or a Ray task failed (its worker died more than :data:`RAY_RETRIES` times, or it could not
    reach the run's directory). The logs written so far stay."""


def seed_config(config, seed):
    """The configuration of one seed: that of ``msev run seed=<seed>``, i.e. ``config`` with
    ``seed`` set and ``montecarlo`` at its single-run defaults."""
    from .schema import MONTECARLO_OFF

    return {**config, "seed": int(seed), "montecarlo": dict(MONTECARLO_OFF)}


def seed_dir(out_dir, seed):
    """The directory of one seed's log: ``<out_dir>/seed=<seed>``."""
    return Path(out_dir) / f"seed={seed}"


def _seed_overrides(overrides, seed):
    """The job's overrides as ``msev run seed=<seed>`` would have them: without the Monte Carlo
    keys, with this seed."""
    keep = [o for o in overrides if not o.lstrip("+~").startswith(("montecarlo", "seed="))]
    return [*keep, f"seed={seed}"]


def _run_one(config, seed, out_dir, overrides):
    from .simulate import execute_cases

    path, status, error, cases = execute_cases(seed_config(config, seed), seed_dir(out_dir, seed),
                                               False, _seed_overrides(overrides, seed),
                                               compiled=True)  # fmt: skip
    return seed, str(path), status, error, cases


def _run_chunk(config, seeds, out_dir, overrides):
    """The seeds of one chunk, one after the other: what a worker runs, with either backend."""
    return [_run_one(config, s, out_dir, overrides) for s in seeds]


def chunks(seeds, workers, largest=LARGEST_CHUNK):
    """The seeds cut into chunks for ``workers`` workers that take them in order as they become
    free (guided self-scheduling).

    Each chunk holds the seeds left over ``2 * workers``, rounded up, at most ``largest`` and at
    least one: large chunks while many seeds are left (few round trips), smaller ones towards
    the end, single seeds last. So the workers finish within about one seed of one another,
    where chunks of one size would leave all but one idle for up to a chunk's time; and every
    worker gets work as long as there are as many seeds as workers.

    Parameters
    ----------
    seeds : sequence of int
        The seeds, in the order they are to run.
    workers : int
        The workers that run the chunks (>= 1).
    largest : int
        The most seeds in one chunk.

    Returns
    -------
    list of list of int
        The chunks, in order; together they are ``seeds``.
    """
    seeds, out, start = list(seeds), [], 0
    while start < len(seeds):
        size = max(1, min(int(largest), math.ceil((len(seeds) - start) / (2 * int(workers)))))
        out.append(seeds[start : start + size])
        start += size
    return out


def _ignore_interrupts():
    """Worker initialiser: Ctrl-C is the parent's to handle (it stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_seeds(config, out_dir, *, overrides=(), jobs=None, progress=False):
    """Run the seeds of ``config["montecarlo"]`` and write their logs under ``out_dir``.

    Parameters
    ----------
    config : dict
        A validated configuration with ``montecarlo.seeds`` > 0: the seeds ``seed`` … ``seed +
        seeds − 1``, on ``montecarlo.backend``.
    out_dir : path-like
        Where the ``seed=<s>/log.h5`` go.
    overrides : sequence of str
        The job's command-line overrides (each log stores those of its own seed).
    jobs : int, optional
        Worker processes (default ``montecarlo.jobs``; −1: every core, with Ray every CPU of the
        cluster).
    progress : bool
        A progress bar over the seeds on stderr.

    Returns
    -------
    list of (seed, path, status, error, cases)
        One entry per seed run, in seed order (``cases``: the case name -> ``(status, RMS
        tracking error)``, as the log has them); with ``resume`` true, the seeds that already
        have a complete log of their configuration are skipped and left out.

    Raises
    ------
    KeyboardInterrupt
        After stopping the workers (with Ray: cancelling the tasks left); the logs written so far
        stay.
    concurrent.futures.process.BrokenProcessPool
        A forked worker died (killed, out of memory); the logs written so far stay.
    SeedsStopped
        A Ray task failed; the tasks left are cancelled, the logs written so far stay.
    """
    from tqdm import tqdm

    from .log import holds_complete_log
    from .parallel import cores

    first, count = int(config["seed"]), int(config["montecarlo"]["seeds"])
    seeds = list(range(first, first + count))
    if config.get("resume"):
        seeds = [s for s in seeds
                 if not holds_complete_log(seed_dir(out_dir, s), seed_config(config, s), IGNORED)]  # fmt: skip
    if not seeds:
        return []
    jobs = config["montecarlo"]["jobs"] if jobs is None else int(jobs)
    on_ray = config["montecarlo"]["backend"] == "ray"
    workers = max(1, min(cores() if jobs == -1 else jobs, len(seeds) - 1))
    overrides = list(overrides)
    bar = tqdm(total=len(seeds), desc="seeds", unit="seed", disable=not progress, leave=False,
               file=sys.stderr)  # fmt: skip
    try:
        # the first seed here: it fills the caches (nominal control, prior model) that the workers
        # load, and the forked workers start with everything it imported, compiled, prepared
        results = [_run_one(config, seeds[0], out_dir, overrides)]
        bar.update()
        rest = seeds[1:]
        if rest and on_ray:
            results += _on_ray(config, rest, out_dir, overrides, jobs, bar)
        elif workers == 1:
            for s in rest:
                results.append(_run_one(config, s, out_dir, overrides))
                bar.update()
        elif rest:
            results += _in_workers(config, rest, out_dir, overrides, workers, bar)
    finally:
        bar.close()
    return sorted(results)


def _in_workers(config, seeds, out_dir, overrides, workers, bar):
    """The seeds in chunks on ``workers`` forked processes."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork"),
                               initializer=_ignore_interrupts)  # fmt: skip
    results = []
    try:
        futures = [pool.submit(_run_chunk, config, c, out_dir, overrides)
                   for c in chunks(seeds, workers)]  # fmt: skip
        for future in as_completed(futures):
            done = future.result()
            results += done
            bar.update(len(done))
    except BaseException:
        # stop at once: the running chunks' finished seeds have their logs, the rest none
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return results


# --------------------------------------------------------------------------------------------
# montecarlo.backend=ray


def ray_init_args(montecarlo, jobs=None):
    """The arguments of ``ray.init`` for the section ``montecarlo`` of a validated configuration:
    the cluster of ``ray_address``, else of the environment variable ``RAY_ADDRESS``, else a new
    local instance with ``jobs`` CPUs (default ``montecarlo.jobs``; −1: every core), no
    dashboard and a small object store."""
    from .parallel import cores

    quiet = {"logging_level": logging.WARNING}  # no "Started a local Ray instance" on stderr
    address = montecarlo.get("ray_address") or os.environ.get("RAY_ADDRESS")
    if address:
        return {"address": address, **quiet}
    jobs = montecarlo["jobs"] if jobs is None else int(jobs)
    return {"address": "local", "num_cpus": cores() if jobs == -1 else jobs,
            "include_dashboard": False, "object_store_memory": RAY_OBJECT_STORE, **quiet}  # fmt: skip


def _import_ray():
    try:
        import ray
    except ImportError as exc:  # validation found it, but it does not import
        from .schema import RAY_EXTRA

        raise MsevError(
            f"montecarlo.backend=ray: Ray does not import ({exc}); {RAY_EXTRA}"
        ) from exc
    return ray


def _ray_chunk(driver, config, seeds, out_dir, overrides):
    """A Ray task: :func:`_run_chunk` in the driver's working directory (so that relative paths,
    the run's directory and ``cache_dir``, are the driver's), with the driver's command line as
    ``sys.argv`` and ``sys.orig_argv`` (which a log's ``/provenance`` records: the command that
    ran the seed, not the Ray worker's)."""
    import platform

    cwd, argv, orig_argv = driver
    here, own = os.getcwd(), (sys.argv, getattr(sys, "orig_argv", None))
    # a cancel (ray.cancel, on Ctrl-C) is a KeyboardInterrupt in the task; where it lands in a
    # weakref's callback Python prints it as an "Exception ignored" traceback, which Ray forwards
    # to the driver's terminal: the cancel is expected, its traceback is not shown
    sys.unraisablehook = _quiet_interrupts
    where = f"the Ray worker on {platform.node()}"
    try:
        os.chdir(cwd)
    except OSError:
        raise MsevError(f"{where} cannot reach the driver's working directory {cwd}: runs/ and "
                        "cache_dir must be on a filesystem that every node shares, at the same "
                        "path (docs/sweeps.md)") from None  # fmt: skip
    try:
        if not Path(out_dir).is_dir():
            raise MsevError(f"{where} cannot reach the run's directory {out_dir} (from {cwd}): it "
                            "must be on a filesystem that every node shares, at the same path "
                            "(docs/sweeps.md)")  # fmt: skip
        sys.argv, sys.orig_argv = list(argv), list(orig_argv)
        return _run_chunk(config, seeds, out_dir, overrides)
    finally:
        sys.argv, sys.orig_argv = own
        os.chdir(here)


def _quiet_interrupts(unraisable):
    """``sys.unraisablehook`` of a Ray task: a KeyboardInterrupt (the task's cancel) says
    nothing; anything else as Python shows it."""
    if not issubclass(unraisable.exc_type, KeyboardInterrupt):
        sys.__unraisablehook__(unraisable)


def _ray_failure(ray, exc, chunk):
    """The one-line reason of a failed Ray task that ran the seeds ``chunk``."""
    cause = exc.cause if isinstance(exc, ray.exceptions.RayTaskError) else exc
    text = str(cause).strip().splitlines()
    reason = f"{type(cause).__name__}: {text[0]}" if text else type(cause).__name__
    if isinstance(cause, MsevError):
        reason = text[0]
    seeds = f"{chunk[0]}" if len(chunk) == 1 else f"{chunk[0]}-{chunk[-1]}"
    return f"the Ray task of the seeds {seeds} failed: {reason}"


def _on_ray(config, seeds, out_dir, overrides, jobs, bar):
    """The seeds in chunks as Ray tasks, at most two chunks per worker in flight; the results as
    the chunks finish. Uses the Ray session of this process if there is one; else connects to (or
    starts) the cluster of :func:`ray_init_args`, and leaves it afterwards."""
    from .parallel import BLAS_THREAD_VARS

    ray = _import_ray()
    started, stopped = not ray.is_initialized(), []
    where = "this process's Ray session"
    if started:
        args = ray_init_args(config["montecarlo"], jobs)
        local = args["address"] == "local"
        where = "a local Ray instance (no dashboard)" if local else f"Ray at {args['address']}"
        try:
            ray.init(**args)
        except Exception as exc:  # noqa: BLE001 - Ray's own, one line for the CLI
            text = str(exc).strip().splitlines() or [type(exc).__name__]
            raise SeedsStopped(f"could not start or reach {where}: {text[0]}") from exc
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        workers = max(1, min(cpus if jobs == -1 else jobs, len(seeds)))
        logging.getLogger("msev").info(
            "msev: %d seed(s) after the first on %s: %d CPU(s), %d worker(s)",
            len(seeds), where, cpus, workers,
        )  # fmt: skip
        threads = {var: os.environ.get(var, "1") for var in BLAS_THREAD_VARS}
        task = ray.remote(_ray_chunk).options(num_cpus=1, max_retries=RAY_RETRIES,
                                              runtime_env={"env_vars": threads})  # fmt: skip
        Path(out_dir).mkdir(parents=True, exist_ok=True)  # the workers check that they see it
        driver = (os.getcwd(), list(sys.argv), list(getattr(sys, "orig_argv", sys.argv)))
        shared = [ray.put(x) for x in (driver, config, overrides)]
        todo, pending, results = chunks(seeds, workers)[::-1], {}, []
        try:
            while todo or pending:
                while todo and len(pending) < 2 * workers:
                    chunk = todo.pop()
                    ref = task.remote(shared[0], shared[1], chunk, str(out_dir), shared[2])
                    pending[ref] = chunk
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    chunk = pending.pop(ref)
                    try:
                        done = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        raise SeedsStopped(_ray_failure(ray, exc, chunk)) from None
                    results += done
                    bar.update(len(done))
        except BaseException:
            # cancel what is left: a running task gets a KeyboardInterrupt (a log being written
            # is removed), a waiting one never starts; the logs of finished seeds stay
            for ref in pending:
                ray.cancel(ref)
            if pending:
                ray.wait(list(pending), num_returns=len(pending), timeout=2.0)
            stopped = [seed for chunk in pending.values() for seed in chunk]
            raise
    finally:
        if started:
            ray.shutdown()
            # leaving Ray kills this job's workers: one that had not yet reacted to its cancel
            # (a loaded machine) leaves the log it was writing as a temporary file
            from .log import LOG_NAME, stale_temporaries

            for seed in stopped:
                for tmp in stale_temporaries(seed_dir(out_dir, seed) / LOG_NAME):
                    tmp.unlink(missing_ok=True)
    return results
