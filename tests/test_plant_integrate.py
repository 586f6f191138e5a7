"""RK4 sample integrator: accuracy against solve_ivp, the on-disk cache, the domain checks."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from msev_cli import state as st
from msev_cli.errors import SimulationFailure
from msev_cli.plant import load
from msev_cli.plant.aircraft import integrate


def disturbed_start(aerosonde):
    tr = aerosonde.trim()
    x0 = tr.x.copy()
    x0[[st.P, st.Q, st.R, st.PHI, st.V]] = [0.05, 0.1, -0.05, 0.1, 0.5]
    u = np.array([0.01, tr.u[st.DE] - 0.05, 0.02])
    wind = np.array([1.0, 1.5, -0.5])
    return x0, u, wind


def test_one_sample_matches_solve_ivp(aerosonde):
    """Default substep: error over one T = 0.5 s sample <= 1e-6 relative (per component,
    relative to max(|x|, 1)) against RK45 at rtol 1e-10 on the same right-hand side."""
    burning = load("aerosonde", mass_rate=-0.01)  # the start time matters: the mass changes
    x0, u, wind = disturbed_start(burning)
    T = 0.5
    steps = []
    for t0 in (0.0, 100.0):
        # the plant's (t, x, u, ...) order is solve_ivp's fun(t, y, *args)
        ref = solve_ivp(burning.closed_derivatives, (t0, t0 + T), x0, method="RK45", args=(u, wind),
                        rtol=1e-10, atol=1e-10).y[:, -1]  # fmt: skip
        x1 = integrate.step(t0, x0, u, burning.params, wind, T, burning.n_sub)
        err = np.max(np.abs(x1 - ref) / np.maximum(np.abs(ref), 1.0))
        assert err <= 1e-6
        # and the error shrinks like h^4: a 5x coarser substep is clearly worse
        coarse = integrate.step(t0, x0, u, burning.params, wind, T, max(1, burning.n_sub // 5))
        assert np.max(np.abs(coarse - ref) / np.maximum(np.abs(ref), 1.0)) > 1e-6
        steps.append(x1)
    assert not np.array_equal(steps[0], steps[1])


def test_simulation_matches_solve_ivp_over_many_samples():
    """20 s with a mass schedule and a new command and gust every sample (inputs held over each
    sample, as in step). Per-sample errors of at most 1e-6 accumulate to at most K * 1e-6
    (measured: 1.0e-6 after 40 samples, in w)."""
    plant = load("aerosonde", mass_rate=-0.005)
    tr = plant.trim()
    k, T = 40, 0.5
    rng = np.random.default_rng(0)
    u = np.tile([0.0, tr.u[st.DE], 0.0], (k, 1))
    u[:, st.DE] += 0.02 * rng.standard_normal(k)
    wind = 0.8 * rng.standard_normal((k, 3))
    traj = plant.simulate(0.0, tr.x, u, wind, T=T)
    x = tr.x.copy()
    for i in range(k):
        x = solve_ivp(plant.closed_derivatives, (i * T, (i + 1) * T), x, args=(u[i], wind[i]),
                      rtol=1e-10, atol=1e-10).y[:, -1]  # fmt: skip
    assert np.max(np.abs(traj[-1] - x) / np.maximum(np.abs(x), 1.0)) <= k * 1e-6


def test_step_is_numba_callable_and_consistent(aerosonde):
    """integrate.step is a compiled function; Aircraft.step and simulate wrap it exactly."""
    from numba import njit

    @njit
    def ten_steps(x, u, params, wind, T, n_sub):
        for k in range(10):
            x = integrate.step(k * T, x, u, params, wind, T, n_sub)
            if integrate.domain_error(x, params) != 0:
                return x
        return x

    x0, u, wind = disturbed_start(aerosonde)
    a = ten_steps(x0, u, aerosonde.params, wind, 0.5, aerosonde.n_sub)
    traj = aerosonde.simulate(0.0, x0, np.tile(u, (10, 1)), np.tile(wind, (10, 1)), T=0.5)
    np.testing.assert_array_equal(a, traj[-1])
    b = x0
    for k in range(10):
        b = aerosonde.step(k * 0.5, b, u, wind, T=0.5)
    np.testing.assert_array_equal(a, b)


def test_saturation_inside_step(aerosonde):
    tr = aerosonde.trim()
    at_limit = aerosonde.step(0.0, tr.x, [0.0, 0.25, 0.0], T=0.5)
    beyond = aerosonde.step(0.0, tr.x, [0.0, 3.0, 0.0], T=0.5)
    np.testing.assert_array_equal(at_limit, beyond)
    u, throttle = aerosonde.applied_inputs(tr.x, [1.0, -1.0, -1.0])
    assert np.all(np.abs(u) <= 0.25) and 0.0 <= throttle <= 1.0


def test_compiled_step_is_cached_on_disk(aerosonde):
    """A fresh interpreter loads step from the on-disk cache instead of compiling it."""
    assert type(integrate.step._cache).__name__ == "FunctionCache"
    tr = aerosonde.trim()  # compile (or load) it here first, with the types the subprocess uses
    integrate.step(0.0, tr.x, tr.u, aerosonde.params, np.zeros(3), 0.5, aerosonde.n_sub)
    code = (
        "import numpy as np\n"
        "from msev_cli.plant import load\nfrom msev_cli.plant.aircraft import integrate\n"
        "p = load('aerosonde'); tr = p.trim()\n"
        "integrate.step(0.0, tr.x, tr.u, p.params, np.zeros(3), 0.5, p.n_sub)\n"
        "print(sum(integrate.step.stats.cache_misses.values()),"
        " sum(integrate.step.stats.cache_hits.values()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    misses, hits = map(int, out.stdout.split())
    assert misses == 0 and hits >= 1


# ---------------------------------------------------------------- the model's domain
def test_domain_error_codes(aerosonde):
    tr = aerosonde.trim()
    assert integrate.domain_error(tr.x, aerosonde.params) == 0
    cases = {
        integrate.DOMAIN_NAN: {st.Q: np.nan},
        integrate.DOMAIN_AIRSPEED: {st.U: 3.0, st.W: 0.0},
        integrate.DOMAIN_THETA: {st.THETA: np.radians(89.0)},
        integrate.DOMAIN_ALPHA: {st.U: 15.0, st.W: 12.0},
    }
    for code, change in cases.items():
        x = tr.x.copy()
        for i, v in change.items():
            x[i] = v
        assert integrate.domain_error(x, aerosonde.params) == code
        assert aerosonde.domain_error(x) == code
        assert code in integrate.DOMAIN_REASONS


def test_failure_reports_step_and_reason(aerosonde):
    tr = aerosonde.trim()
    k = 200
    # full nose-down elevator: a dive through theta = -85 deg after a few samples
    with pytest.raises(SimulationFailure, match="theta") as info:
        aerosonde.simulate(0.0, tr.x, np.tile([0.0, 0.25, 0.0], (k, 1)), T=0.5)
    assert 0 < info.value.step < k
    assert np.all(np.isfinite(info.value.trajectory[: info.value.step + 1]))
    # a NaN in the wind at sample 50: reported at sample 51, not propagated silently
    wind = np.zeros((k, 3))
    wind[50, 1] = np.nan
    with pytest.raises(SimulationFailure, match="NaN") as info:
        aerosonde.simulate(0.0, tr.x, np.tile(tr.u * [0, 1, 0], (k, 1)), wind, T=0.5)
    assert info.value.step == 51
    # a start below the minimum airspeed fails at step 0
    x0 = tr.x.copy()
    x0[st.U] = 4.0
    with pytest.raises(SimulationFailure, match="min_airspeed") as info:
        aerosonde.simulate(0.0, x0, np.tile(tr.u, (3, 1)), T=0.5)
    assert info.value.step == 0
    # Aircraft.step checks too
    x0 = tr.x.copy()
    x0[st.THETA] = np.radians(88.0)
    with pytest.raises(SimulationFailure, match="theta"):
        aerosonde.step(0.0, x0, tr.u, T=0.5)


def test_a_zero_airspeed_inside_a_step_is_a_domain_failure_not_an_exception(aerosonde):
    # the air moves with the aircraft: Va = 0, and the right-hand side divides by it (p b / 2Va);
    # NumPy's error model gives a NaN state, which the domain check reports
    tr = aerosonde.trim()
    x0 = tr.x.copy()
    wind = x0[[st.U, st.V, st.W]].copy()
    x1 = integrate.step(0.0, x0, tr.u, aerosonde.params, wind, 0.5, aerosonde.n_sub)
    assert not np.all(np.isfinite(x1))
    assert integrate.domain_error(x1, aerosonde.params) == integrate.DOMAIN_NAN


def test_the_dop853_tableau_is_the_published_one_and_has_order_eight():
    from scipy.integrate._ivp import dop853_coefficients as scipy_table

    from msev_cli.plant.aircraft import dop853_tableau as tab

    # the same numbers as SciPy's transcription of Hairer's DOP853 (its first 12 stages)
    assert np.array_equal(tab.A, scipy_table.A[:12, :12])
    assert np.array_equal(tab.B, scipy_table.B) and np.array_equal(tab.C, scipy_table.C[:12])
    # consistency, and the quadrature conditions of order 8: sum b c^(k-1) = 1/k
    np.testing.assert_allclose(tab.A.sum(axis=1), tab.C, atol=1e-14)
    for k in range(1, 9):
        assert tab.B @ tab.C ** (k - 1) == pytest.approx(1.0 / k, abs=1e-13)


def test_the_fixed_step_dop853_converges_with_order_eight(aerosonde):
    # the error of one sample against DOP853 at 1e-13, as the step is halved: about 2^8 smaller
    from scipy.integrate import solve_ivp

    tr = aerosonde.trim()
    x0 = tr.x.copy()
    x0[[st.P, st.Q, st.R, st.PHI, st.V, st.W]] = [0.05, 0.3, -0.05, 0.1, 0.5, 2.0]
    u = np.array([0.0, tr.u[st.DE] + 0.1, 0.0])
    wind = np.array([0.5, 0.0, 1.0])

    def rhs(t, x):
        return aerosonde.closed_derivatives(t, x, u, wind)

    ref = solve_ivp(rhs, (0, 0.5), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errors = []
    for n in (5, 10):  # h = 0.1 and 0.05 s: in the asymptotic range (h |lambda| <= 1.1)
        x1 = integrate.step(0.0, x0, u, aerosonde.params, wind, 0.5, n)
        errors.append(np.max(np.abs(x1 - ref) / np.maximum(np.abs(ref), 1.0)))
    assert 2**6 < errors[0] / errors[1] < 2**10, errors
    # and the plant's own steps (5 per 0.5 s) meet the accuracy bound with a wide margin
    x5 = integrate.step(0.0, x0, u, aerosonde.params, wind, 0.5, aerosonde.n_substeps(0.5))
    assert np.max(np.abs(x5 - ref) / np.maximum(np.abs(ref), 1.0)) < 1e-6
