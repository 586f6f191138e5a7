"""Benchmark: the per-step computation of each control law, and the LQG/MSEV ratio (issue 12 §5).

The paper's introduction: MSEV is the adaptive LQG controller's analogue "at a much lower
computational cost". Both recompute their gain whenever Θ̂ changes, which the adaptive cases do
at every step. Two measures, at n = 2, 4, 8:

- **gain**: the law's gain for one estimated model (``controller.gain(Φ, Ψ, Γ)``): MSEV's
  eq. (3b) against LQG's discrete algebraic Riccati equation (SciPy);
- **step**: a whole controller step (``control`` and ``commit``: the estimator of eq. (12), the
  predictor, the model and the gain) of the adaptive case, on a recorded output of the loop.

Models are the ARMAX models of a random stable set (a fixed seed); each time is the best of 5
repetitions of 200 calls. Prints every time and the LQG/MSEV ratios; exits non-zero if the gain
ratio at n = 4 is below 10.

Run: ``make bench`` or ``.venv/bin/python bench/bench_laws.py``.
"""

import sys
import time

import numpy as np

from msev_cli.controllers.lqg import LQGController
from msev_cli.controllers.msev import MSEVController
from msev_cli.innovations import observer_form

ORDERS = (2, 4, 8)
MIN_RATIO = 10.0
REPEAT, CALLS = 5, 200


def _models(n, count, rng):
    out = []
    while len(out) < count:
        poles = rng.uniform(-0.9, 0.9, size=n)
        a = np.poly(poles)[1:]
        b = rng.normal(size=n)
        d = np.poly(rng.uniform(-0.5, 0.5, size=n))[1:]
        out.append(observer_form(a, b, d)[:3])
    return out


def _laws(n):
    W, S = [1.0] + [0.0] * (n - 1), [0.0] * n
    options = {"p0": 100.0, "forgetting": 1.0, "residual": "posterior", "max_trace": None,
               "reset_trace": None}  # fmt: skip
    return {
        "msev": MSEVController("msev", n, W, S, 0.5, **options),
        "lqg": LQGController("lqg", n, W, S, 0.5, **options),
    }


def _best(fn):
    best = float("inf")
    for _ in range(REPEAT):
        start = time.perf_counter()
        for _ in range(CALLS):
            fn()
        best = min(best, (time.perf_counter() - start) / CALLS)
    return best


def gain_time(law, models):
    it = iter(models * (REPEAT * CALLS // len(models) + 1))
    return _best(lambda: law.gain(*next(it)))


def step_time(law, y, u):
    k = [0]

    def step():
        i = k[0] % len(y)
        law.control(y[i])
        law.commit(u[i])
        k[0] += 1

    return _best(step)


def main():
    rng = np.random.default_rng(12)
    y = rng.normal(size=REPEAT * CALLS)
    u = rng.normal(size=REPEAT * CALLS)
    ok = True
    print(f"{'n':>3} {'law':>5} {'gain':>10} {'step':>10}")
    for n in ORDERS:
        models = _models(n, 50, rng)
        times = {}
        for name, law in _laws(n).items():
            times[name] = gain_time(law, models), step_time(law, y, u)
            print(f"{n:>3} {name:>5} {times[name][0] * 1e6:8.1f} us {times[name][1] * 1e6:8.1f} us")
        gain_ratio = times["lqg"][0] / times["msev"][0]
        step_ratio = times["lqg"][1] / times["msev"][1]
        print(f"    LQG/MSEV at n = {n}: gain {gain_ratio:.0f}x, whole step {step_ratio:.1f}x")
        if n == 4:
            ok &= gain_ratio >= MIN_RATIO
    print(f"gain ratio at n = 4 must be >= {MIN_RATIO:.0f}: {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
