"""Benchmark: one T = 0.5 s sample of the aircraft, msev's compiled RK4 against solve_ivp.

msev: ``msev_cli.plant.aircraft.integrate.step`` (numba, RK4, default substep).
Baseline: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-8; atol scipy's default 1e-6, and 1e-10)
on the same right-hand side written in plain numpy (``msev_cli.plant.aircraft.numpy_model``).
Accuracy is measured against DOP853 at rtol = atol = 1e-13, per component relative to
max(|x|, 1), and must be <= 1e-6. The speed-up is taken against the fastest baseline setting that
meets that accuracy. Prints the speed-up and the cost of one right-hand-side evaluation; exits
non-zero if the speed-up is below 30 or no setting meets the accuracy.

Run: ``make bench`` or ``.venv/bin/python bench/bench_plant.py``.
"""

import sys
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from msev_cli import state as st
from msev_cli.plant import load
from msev_cli.plant.aircraft import integrate, numpy_model

T = 0.5
MIN_RATIO = 30.0
TOL = 1e-6


@njit(cache=False)
def _rhs_loop(n, x, u, params, wind):
    out = np.empty(12)
    acc = 0.0
    for i in range(n):
        x[st.Q] = 0.1 + 1e-9 * i  # defeat loop-invariant hoisting
        integrate.closed_derivatives(0.0, x, u, params, wind, out)
        acc += out[st.W]
    return acc


def best_time(fn, repeat, number):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def rel_err(x, ref):
    return float(np.max(np.abs(x - ref) / np.maximum(np.abs(ref), 1.0)))


def main():
    plant = load("aerosonde")
    p = plant.params
    tr = plant.trim()
    x0 = tr.x.copy()
    x0[[st.P, st.Q, st.R, st.PHI, st.V]] = [0.05, 0.1, -0.05, 0.1, 0.5]
    u = np.array([0.01, tr.u[st.DE] - 0.05, 0.02])
    wind = np.array([1.0, 1.5, -0.5])
    n_sub = plant.n_sub

    def rhs_numba(t, x):
        return plant.closed_derivatives(t, x, u, wind)

    def rhs_numpy(t, x):
        return numpy_model.closed_derivatives(t, x, u, p, wind)

    ref = solve_ivp(rhs_numba, (0, T), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    x_msev = integrate.step(0.0, x0, u, p, wind, T, n_sub)  # also warms the compiled code
    err_msev = rel_err(x_msev, ref)
    t_msev = best_time(lambda: integrate.step(0.0, x0, u, p, wind, T, n_sub), 7, 200)

    baselines = []
    for atol in (1e-6, 1e-10):
        sol = solve_ivp(rhs_numpy, (0, T), x0, method="RK45", rtol=1e-8, atol=atol)
        t_ivp = best_time(
            lambda atol=atol: solve_ivp(rhs_numpy, (0, T), x0, method="RK45", rtol=1e-8, atol=atol),
            5,
            5,
        )
        baselines.append((atol, sol.nfev, rel_err(sol.y[:, -1], ref), t_ivp))
    _rhs_loop(10, x0.copy(), u, p, wind)
    n_eval = 200_000
    t_rhs = best_time(lambda: _rhs_loop(n_eval, x0.copy(), u, p, wind), 5, 1) / n_eval
    t_rhs_numpy = best_time(lambda: rhs_numpy(0.0, x0), 5, 200)

    print(f"one sample T = {T} s, closed loop (autothrottle + lateral loop), gusts (1, 1.5, -0.5)")
    method = plant.config["integrator"]
    stages = {"dop853": 12, "rk4": 4}[method]
    print(f"  msev integrate.step : {method}, {n_sub} steps, {stages * n_sub} RHS evaluations")
    print(f"      time {t_msev * 1e6:9.1f} us   error {err_msev:.2e}")
    for atol, nfev, err, t_ivp in baselines:
        print(f"  solve_ivp RK45 rtol 1e-8 atol {atol:g}, plain-numpy RHS, {nfev} evaluations")
        print(f"      time {t_ivp * 1e6:9.1f} us   error {err:.2e}   ratio {t_ivp / t_msev:.0f}x")
    accurate = [b for b in baselines if b[2] <= TOL]
    ratio = min(b[3] for b in accurate) / t_msev if accurate else 0.0
    print(
        f"  speed-up at equal accuracy (<= {TOL:g}): {ratio:.0f}x  (required >= {MIN_RATIO:.0f}x)"
    )
    print(
        f"  one RHS evaluation: compiled {t_rhs * 1e9:.0f} ns, plain numpy {t_rhs_numpy * 1e6:.1f} us"
    )
    ok = ratio >= MIN_RATIO and err_msev <= TOL
    if not ok:
        print("FAILED: speed-up or accuracy requirement not met", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
