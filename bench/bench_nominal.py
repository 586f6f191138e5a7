"""Benchmark: the nominal control of eq. (31) on the default trajectory (1200 samples, T = 0.5 s).

Times :func:`msev_cli.plant.aircraft.nominal.compute_nominal` (no result cache) for N = 4 and N = 20 with the
default optimiser (compiled bounded Brent), after a warm-up call that loads (or, on a cold numba
cache, builds) the compiled kernels. Wall time is the best of ``REPEAT`` runs; CPU time is that of
the same run; N = 4 and N = 20 alternate. Also runs N = 2 and N = 1, the bounded secant for N = 4
and 20, and the paper's Nelder–Mead for N = 4, and prints the model evaluations per sample and the
§5 measures of each run, and the load average (other jobs inflate the wall time).

Exits non-zero if N = 4 takes more than 2 s wall or N = 20 more than 6 times N = 4.

Run: ``make bench`` or ``.venv/bin/python bench/bench_nominal.py``.
"""

import os
import sys
import time

from msev_cli import trajectory
from msev_cli.plant import load
from msev_cli.plant.aircraft import nominal

T = 0.5
REPEAT = 3
LIMIT_N4 = 2.0  # s wall
LIMIT_RATIO = 6.0


def timed(fn, repeat):
    best, cpu, result = float("inf"), None, None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        r = fn()
        w, c = time.perf_counter() - w0, time.process_time() - c0
        if w < best:
            best, cpu, result = w, c, r
    return best, cpu, result


def main():
    t0 = time.perf_counter()
    aircraft = load("aerosonde")
    traj = trajectory.load("paper")
    K = traj.samples
    nominal.compute_nominal(aircraft, traj, T, 5, 4)  # load or build the compiled kernels
    print(f"setup (imports, plant, kernels from the numba cache): {time.perf_counter() - t0:.2f} s")
    print(f"trajectory {traj.name!r}, K = {K} samples, T = {T} s, defaults of conf/nominal")
    print("load average before: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    print(f"{'method':<12} {'N':>3} {'wall s':>8} {'cpu s':>7} {'evals/sample':>13} "
          f"{'RMS defl. m':>12} {'TV(δE) rad':>11} {'at bound':>9}")  # fmt: skip

    def run(method, n):
        return nominal.compute_nominal(aircraft, traj, T, K, n, method=method)

    # N = 4 and N = 20 interleaved, best of REPEAT each, so that a load change hits both alike
    best = {4: (float("inf"), None, None), 20: (float("inf"), None, None)}
    for _ in range(REPEAT):
        for n in (4, 20):
            wall, cpu, r = timed(lambda n=n: run("bounded", n), 1)
            if wall < best[n][0]:
                best[n] = (wall, cpu, r)
    cases = [("bounded", 4, *best[4]), ("bounded", 20, *best[20])]
    for method, n in (
        ("bounded", 2),
        ("bounded", 1),
        ("secant", 4),
        ("secant", 20),
        ("nelder-mead", 4),
    ):
        cases.append((method, n, *timed(lambda m=method, n=n: run(m, n), 1)))
    rows = {}
    for method, n, wall, cpu, r in cases:
        s = r.summary()
        rows[(method, n)] = (wall, cpu)
        print(
            f"{method:<12} {n:>3} {wall:>8.2f} {cpu:>7.2f} {s['evaluations_per_sample']:>13.2f} "
            f"{s['rms_deflection']:>12.4f} {s['total_variation']:>11.4f} "
            f"{s['fraction_at_bound']:>9.3f}"
        )
    (n4, c4), (n20, c20) = rows[("bounded", 4)], rows[("bounded", 20)]
    ratio = n20 / n4
    print(
        f"N=4: {n4:.2f} s wall (limit {LIMIT_N4} s); N=20 / N=4 = {ratio:.2f} wall, "
        f"{c20 / c4:.2f} cpu (limit {LIMIT_RATIO})"
    )
    print("load average after: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    ok = n4 <= LIMIT_N4 and ratio <= LIMIT_RATIO
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
