"""Benchmark: many seeds of the default experiment, a sweep over seed against Monte Carlo mode
(issue 15 §1, §4).

The same N seeds of the default experiment (three cases, 1200 samples, nominal cache warm) run in
one session, each way in a fresh ``msev`` process timed from start to exit:

- today's way, the issue's: ``msev run -m seed=range(S,S+N) hydra/launcher=joblib`` (a job per
  seed, every core) with the code of the day the issue was filed (``--ref``, default 61734b9,
  checked out into a temporary git worktree as ``bench/same_logs.py`` does);
- the same sweep with the current code, which shares every speed-up but Monte Carlo mode's own;
- Monte Carlo mode: ``msev run seed=S montecarlo.seeds=N log=light`` (one job, warm workers on
  every core).

It prints the wall times, the ratios (the requirement: at least 5 against today's way), the time that 1000 seeds take
in Monte Carlo mode extrapolated from N (the requirement: at most 2 minutes on 2 cores: N seeds
plus 1000 − N times the cost of a seed more, the difference between N seeds and 4 seeds over
N − 4), the disk
use per seed of both log levels, and the peak memory (the proportional set size, PSS, summed over
the process tree, sampled every 0.1 s) of each run. Exits 1 when a requirement is not met.

``--seeds N`` sets N (default 200: with fewer, the start-up of Monte Carlo mode, ~5 s, weighs on the ratio); ``--thousand`` also runs the 1000 seeds themselves, full and light
logs, and reports their wall time, peak memory and disk use.

Run: ``make bench`` or ``.venv/bin/python bench/bench_montecarlo.py [--seeds N] [--thousand]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from same_logs import checkout  # noqa: E402  (a script beside this one)

MIN_RATIO = 5.0
#: The seeds of the short Monte Carlo run that measures the start-up (so that a seed more is
#: the difference of two runs, not the mean over a run that includes the start-up).
FEW = 4
MAX_THOUSAND_S = 120.0


def _tree(root):
    """PIDs of ``root`` and all its descendants, from /proc."""
    children = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(stat.parent.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo += children.get(pid, [])
    return out


def _pss_bytes(pid):
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return 0


def timed(cmd, cwd, env=None):
    """Run ``cmd``; return (wall seconds, peak PSS of its process tree in bytes)."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=env)  # fmt: skip
    peak = [0]

    def sample():
        while proc.poll() is None:
            peak[0] = max(peak[0], sum(_pss_bytes(p) for p in _tree(proc.pid)))
            time.sleep(0.1)

    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    _, err = proc.communicate()
    wall = time.perf_counter() - start
    watcher.join()
    if proc.returncode != 0:
        sys.exit(f"failed ({proc.returncode}): {' '.join(cmd)}\n{err.decode()[-2000:]}")
    return wall, peak[0]


def disk(path):
    return sum(p.stat().st_size for p in Path(path).rglob("*") if p.is_file())


def logs_bytes(path):
    return sum(p.stat().st_size for p in Path(path).rglob("log.h5"))


def msev(*args):
    return [sys.executable, "-m", "msev_cli", "run", *args, "progress=false"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=200, help="N seeds of each way (default 200)")
    parser.add_argument("--ref", default="61734b9",
                        help="the git revision of today's way (default 61734b9)")  # fmt: skip
    parser.add_argument("--thousand", action="store_true", help="also run 1000 seeds, both levels")
    opts = parser.parse_args(argv)
    if opts.seeds <= FEW:
        parser.error(f"--seeds must be more than {FEW}")
    n, first = opts.seeds, 1000
    cores = len(os.sched_getaffinity(0))
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        cache = f"cache_dir={os.path.join(tmp, 'cache')}"
        # fill the nominal-control and prior caches (and numba's) before anything is timed
        subprocess.run(msev(cache, "hydra.run.dir=warm"), cwd=tmp, check=True,
                       capture_output=True)  # fmt: skip
        sweep_args = ("-m", f"seed=range({first},{first + n})", "hydra/launcher=joblib")
        old_src = Path(tmp) / "ref"
        checkout(opts.ref, old_src)
        try:
            old_env = {**os.environ, "PYTHONPATH": str(old_src)}
            old_cache = f"cache_dir={os.path.join(tmp, 'ref-cache')}"
            # its numba kernels compiled and its caches filled before it is timed, too
            subprocess.run(msev(old_cache, "hydra.run.dir=ref-warm"), cwd=tmp, check=True,
                           capture_output=True, env=old_env)  # fmt: skip
            today, _ = timed(msev(*sweep_args, old_cache, "hydra.sweep.dir=ref-sweep"), tmp,
                             old_env)  # fmt: skip
        finally:
            subprocess.run(["git", "-C", str(Path(__file__).resolve().parents[1]), "worktree",
                            "remove", "--force", str(old_src)], capture_output=True)  # fmt: skip
        sweep, sweep_mem = timed(msev(*sweep_args, cache, "hydra.sweep.dir=sweep"), tmp)
        mc, mc_mem = timed(msev(f"seed={first}", f"montecarlo.seeds={n}", "log=light", cache,
                                "hydra.run.dir=mc"), tmp)  # fmt: skip
        # the cost of one more seed: the same study with FEW seeds, whose time is mostly start-up
        few, _ = timed(msev(f"seed={first}", f"montecarlo.seeds={FEW}", "log=light", cache,
                            "hydra.run.dir=few"), tmp)  # fmt: skip
        marginal = (mc - few) / (n - FEW)
        full_per_seed = logs_bytes(Path(tmp) / "sweep") / n
        light_per_seed = logs_bytes(Path(tmp) / "mc") / n
        ratio, ratio_now = today / mc, sweep / mc
        thousand = mc + (1000 - n) * marginal
        print(f"{n} seeds of the default experiment on {cores} cores, nominal cache warm:")
        print(f"  today's way, -m seed=... hydra/launcher=joblib at {opts.ref}: {today:7.2f} s wall "
              f"({today / n:.3f} s a seed)")  # fmt: skip
        print(f"  -m seed=... hydra/launcher=joblib, current code: {sweep:7.2f} s wall "
              f"({sweep / n:.3f} s a seed), peak PSS {sweep_mem / 2**20:.0f} MiB")  # fmt: skip
        print(f"  montecarlo.seeds={n} log=light:    {mc:7.2f} s wall ({mc / n:.3f} s a seed)"
              f", peak PSS {mc_mem / 2**20:.0f} MiB")  # fmt: skip
        print(f"  ratio today's way / Monte Carlo: {ratio:.2f} (at least {MIN_RATIO:g}); "
              f"current sweep / Monte Carlo: {ratio_now:.2f}")  # fmt: skip
        print(
            f"  Monte Carlo with {FEW} seeds: {few:.2f} s wall; a seed more costs "
            f"{marginal:.3f} s wall"
        )
        print(
            f"  1000 seeds extrapolated, {n} seeds + {1000 - n} x {marginal:.3f} s: "
            f"{thousand:.0f} s (at most {MAX_THOUSAND_S:g} s)"
        )
        print(f"  log per seed: full {full_per_seed / 2**20:.2f} MiB, light "
              f"{light_per_seed / 2**20:.2f} MiB; 1000 seeds: full {full_per_seed * 1e3 / 2**30:.2f}"
              f" GiB, light {light_per_seed * 1e3 / 2**30:.2f} GiB")  # fmt: skip
        ok = ratio >= MIN_RATIO and thousand <= MAX_THOUSAND_S
        if opts.thousand:
            for level in ("light", "full"):
                wall, mem = timed(msev("montecarlo.seeds=1000", f"log={level}", cache,
                                       f"hydra.run.dir=k-{level}"), tmp)  # fmt: skip
                size = disk(Path(tmp) / f"k-{level}")
                print(f"  1000 seeds, log={level}: {wall:.1f} s wall, peak PSS "
                      f"{mem / 2**20:.0f} MiB, {size / 2**30:.2f} GiB on disk")  # fmt: skip
                if level == "light":
                    ok = ok and wall <= MAX_THOUSAND_S
                ok = ok and mem < 2 * 2**30
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
