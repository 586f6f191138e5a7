"""Benchmark: the default run on a JSBSim aircraft (``msev run plant=jsbsim``: the c172x, its
preset trajectory, three cases, 1200 samples), end to end (issue 13 §5).

Times ``msev run plant=jsbsim`` as a subprocess with a cache directory that already holds its
nominal control, prior and linearisation (warm: computed once first, untimed, and reported as
the cold time), and prints the warm time's ratio to the 20 s limit; beside it, the warm default
run of the Aerosonde (``msev run``, msev's own model) and the ratio of the two. Exits non-zero if
the warm limit is exceeded. ``--aircraft f16`` times another preset.

Run: ``make bench`` or ``.venv/bin/python bench/bench_jsbsim.py``.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

LIMIT = 20.0


def timed_run(workdir, cache, name, aircraft):
    """Wall time of one ``msev run`` of ``aircraft`` (None: the Aerosonde, the default plant)."""
    plant = [] if aircraft is None else ["plant=jsbsim", f"plant.aircraft={aircraft}"]
    cmd = [sys.executable, "-m", "msev_cli", "run", *plant, f"cache_dir={cache}",
           f"hydra.run.dir={name}", "progress=false"]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(cmd, cwd=workdir, check=True, capture_output=True, env={**os.environ})
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aircraft", default="c172x")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cache = os.path.join(tmp, "cache")
        cold = timed_run(tmp, cache, "cold", args.aircraft)
        warm = timed_run(tmp, cache, "warm", args.aircraft)
        timed_run(tmp, cache, "aerosonde-cold", None)
        aerosonde = timed_run(tmp, cache, "aerosonde-warm", None)
    ratio = warm / LIMIT
    print(f"msev run plant=jsbsim plant.aircraft={args.aircraft} (cold cache): {cold:6.1f} s wall")
    print(f"msev run plant=jsbsim plant.aircraft={args.aircraft} (warm cache): {warm:6.2f} s wall"
          f" = {ratio:.2f} x the {LIMIT:.0f} s limit")  # fmt: skip
    print(f"msev run (the Aerosonde, warm cache): {aerosonde:6.2f} s wall; the JSBSim run takes "
          f"{warm / aerosonde:.1f} x as long")  # fmt: skip
    print(f"load average: {os.getloadavg()[0]:.2f}")
    return 0 if ratio <= 1.0 else 1


if __name__ == "__main__":
    sys.exit(main())
