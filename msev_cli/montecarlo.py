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
- the MSEV cases in calm air run in the loop compiled whole (:mod:`msev_cli.compiled_loop`, bitwise
  the Python loop of a single run, without its wall time per step);
- ``log=light`` keeps only the metrics and the series of the report's figures.

A seed that fails is recorded as failed, like any run, and the others go on.
"""

from __future__ import annotations

import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

__all__ = ["run_seeds", "seed_config", "seed_dir"]

#: The keys that a seed's log does not depend on, aside for ``resume=true`` (those that
#: conf/config.yaml leaves out of job directory names, ``montecarlo.jobs`` aside).
IGNORED = ("resume", "overwrite", "progress", "cache_dir")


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
    return [_run_one(config, s, out_dir, overrides) for s in seeds]


def _ignore_interrupts():
    """Worker initialiser: Ctrl-C is the parent's to handle (it stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_seeds(config, out_dir, *, overrides=(), jobs=None, progress=False):
    """Run the seeds of ``config["montecarlo"]`` and write their logs under ``out_dir``.

    Parameters
    ----------
    config : dict
        A validated configuration with ``montecarlo.seeds`` > 0: the seeds ``seed`` … ``seed +
        seeds − 1``.
    out_dir : path-like
        Where the ``seed=<s>/log.h5`` go.
    overrides : sequence of str
        The job's command-line overrides (each log stores those of its own seed).
    jobs : int, optional
        Worker processes (default ``montecarlo.jobs``; −1: every core).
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
        After stopping the workers; the logs written so far stay.
    concurrent.futures.process.BrokenProcessPool
        A worker died (killed, out of memory); the logs written so far stay.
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
    workers = max(1, min(cores() if jobs == -1 else jobs, len(seeds) - 1))
    overrides = list(overrides)
    bar = tqdm(total=len(seeds), desc="seeds", unit="seed", disable=not progress, leave=False,
               file=sys.stderr)  # fmt: skip
    try:
        # the first seed here: the workers fork with everything it imported, compiled, prepared
        results = [_run_one(config, seeds[0], out_dir, overrides)]
        bar.update()
        rest = seeds[1:]
        if workers == 1:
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
    size = max(1, min(8, len(seeds) // (4 * workers)))
    chunks = [seeds[i : i + size] for i in range(0, len(seeds), size)]
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork"),
                               initializer=_ignore_interrupts)  # fmt: skip
    results = []
    try:
        futures = [pool.submit(_run_chunk, config, c, out_dir, overrides) for c in chunks]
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
