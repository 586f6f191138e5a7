"""Benchmark: an 8-job sweep on this machine's cores, joblib launcher against sequential (issue 7 §2).

The same 8 jobs (the default experiment, 1200 samples, seeds 1-8, nominal cache warm) run once with
Hydra's basic (sequential) launcher and once with ``hydra/launcher=joblib`` (n_jobs = CPU count).
Prints both wall times and their ratio; the requirement is a ratio <= 0.7 on 2 cores. Exits
non-zero above it. When Ray is installed (``msev[ray]``), the same sweep also runs with
``hydra/launcher=ray_local`` and its ratio to joblib is printed (informative, no limit), with the
start-up cost of a local Ray instance (``ray.init`` and ``ray.shutdown`` alone).

Run: ``make bench`` or ``.venv/bin/python bench/bench_sweep.py``.
"""

import os
import subprocess
import sys
import tempfile
import time

JOBS = ["seed=range(1,9)", "progress=false"]
LIMIT = 0.7


def sweep(workdir, cache, name, *launcher):
    cmd = [sys.executable, "-m", "msev_cli", "run", "-m", *launcher, *JOBS]
    cmd += [f"cache_dir={cache}", f"hydra.sweep.dir={name}"]
    start = time.perf_counter()
    subprocess.run(cmd, cwd=workdir, check=True, capture_output=True)
    return time.perf_counter() - start


def main():
    with tempfile.TemporaryDirectory() as tmp:
        cache = os.path.join(tmp, "cache")
        subprocess.run(
            [sys.executable, "-m", "msev_cli", "run", f"cache_dir={cache}",
             "hydra.run.dir=warm"],
            cwd=tmp, check=True, capture_output=True,
        )  # fmt: skip
        sequential = sweep(tmp, cache, "seq")
        parallel = sweep(tmp, cache, "par", "hydra/launcher=joblib")
        ray = None
        try:
            import ray as _ray  # noqa: F401 - only whether the extra is installed
        except ImportError:
            pass
        else:
            ray = sweep(tmp, cache, "ray", "hydra/launcher=ray_local")
    ratio = parallel / sequential
    print(f"8 jobs sequential: {sequential:6.2f} s wall")
    print(f"8 jobs joblib ({os.cpu_count()} cores): {parallel:6.2f} s wall")
    print(f"ratio parallel / sequential: {ratio:.3f} (limit {LIMIT})")
    if ray is not None:
        print(f"8 jobs ray_local ({os.cpu_count()} cores): {ray:6.2f} s wall; ray / joblib "
              f"{ray / parallel:.2f}; ray.init + shutdown alone {_ray_start_up():.2f} s")  # fmt: skip
    return 0 if ratio <= LIMIT else 1


def _ray_start_up():
    code = ("import time, ray; t = time.perf_counter(); "
            "ray.init(include_dashboard=False, object_store_memory=100_000_000); ray.shutdown(); "
            "print(time.perf_counter() - t)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    sys.exit(main())
