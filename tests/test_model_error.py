"""The model error (issue 22 §5, docs/model.md): the relative ℓ2 distance of the first M Markov
parameters of the estimated B̂/Â from the truth's, checked against SciPy's impulse responses and
zero-order-hold discretisation, on a synthetic linear plant whose exact ARMAX model is known."""

import numpy as np
import pytest
import scipy.signal

from msev_cli.model_error import (
    MARKOV_SAMPLES,
    armax_markov,
    discrete_markov,
    markov_distance,
    model_errors,
)


def dimpulse(num, den, length):
    """h(1) … h(length) of num(z)/den(z) by scipy.signal.dimpulse (h(0) left out)."""
    _, (h,) = scipy.signal.dimpulse((num, den, 1.0), n=length + 1)
    return h[1:, 0]


def test_the_markov_parameters_of_b_over_a_are_its_impulse_response():
    rng = np.random.default_rng(5)
    for n in (1, 2, 4):
        theta = rng.normal(scale=0.5, size=(6, 3 * n))
        got = armax_markov(theta, n, 30)
        for row, h in zip(theta, got, strict=True):
            a, b = row[:n], row[n : 2 * n]
            # B(q⁻¹)/A(q⁻¹) = (b₁zⁿ⁻¹ + … + bₙ)/(zⁿ + a₁zⁿ⁻¹ + … + aₙ)
            np.testing.assert_allclose(h, dimpulse(b, np.r_[1.0, a], 30), rtol=1e-10, atol=1e-12)
    assert armax_markov(theta[0], 4).shape == (MARKOV_SAMPLES,)
    theta[2, 0] = np.nan  # a step that did not run
    assert np.isnan(armax_markov(theta, 4)[2]).all()


def synthetic_plant():
    """A continuous plant like the aircraft's elevator-to-altitude: a damped second-order mode
    and an integrator, G(s) = 2(s + 0.5)/(s (s² + 0.8 s + 1.2)), in controllable form."""
    num, den = [2.0, 1.0], [1.0, 0.8, 1.2, 0.0]
    A, B, C, D = scipy.signal.tf2ss(num, den)
    return A, B, C, D


def exact_armax(T):
    """The plant's exact ARMAX B/A at T, from SciPy's zero-order hold: Θ = [a, b] of order 3."""
    A, B, C, D = synthetic_plant()
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), T, method="zoh")
    num, den = scipy.signal.ss2tf(Ad, Bd, Cd, Dd)
    num, den = num[0] / den[0], den / den[0]
    assert abs(num[0]) < 1e-12  # strictly proper: b₀ = 0, one sample of delay
    return np.r_[den[1:], num[1:]], (Ad, Bd, Cd)


def test_the_model_error_is_zero_for_the_exact_model_and_grows_with_its_error():
    T = 0.5
    theta, (Ad, Bd, Cd) = exact_armax(T)
    truth = discrete_markov(Ad, Bd[:, 0], Cd[0])
    # the discretised plant's pole at z = 1: the altitude-like integrator
    assert np.isclose(np.abs(np.linalg.eigvals(Ad)).max(), 1.0)
    _, (reference,) = scipy.signal.dimpulse((Ad, Bd, Cd, np.zeros((1, 1)), T),
                                            n=MARKOV_SAMPLES + 1)  # fmt: skip
    np.testing.assert_allclose(truth, reference[1:, 0], rtol=1e-12)
    assert model_errors(theta[None, :], 3, truth)[0] == pytest.approx(0.0, abs=1e-12)
    direction = np.random.default_rng(1).normal(size=theta.size)
    errors = [model_errors((theta + eps * direction)[None, :], 3, truth)[0]
              for eps in (1e-6, 1e-4, 1e-3, 1e-2)]  # fmt: skip
    assert errors[0] < 1e-4 and np.all(np.diff(errors) > 0)
    # small perturbations: linear in their size
    assert errors[2] / errors[1] == pytest.approx(10.0, rel=0.05)
    # a model of another order that has the same B/A: zero too (a pole-zero pair added)
    a, b = np.r_[1.0, theta[:3]], np.r_[0.0, theta[3:]]
    extra = [1.0, -0.4]
    higher = np.r_[np.convolve(a, extra)[1:], np.convolve(b, extra)[1:]]
    assert model_errors(higher[None, :], 4, truth)[0] == pytest.approx(0.0, abs=1e-10)


def test_the_distance_is_relative_and_nan_where_either_is_unknown():
    h = np.array([1.0, 2.0, 2.0])
    assert markov_distance(h, h) == 0.0
    assert markov_distance(2 * h, h) == pytest.approx(1.0)
    assert markov_distance(np.zeros(3), h) == pytest.approx(1.0)
    rows = markov_distance(np.array([h, [np.nan, 0, 0], h]), np.array([h, h, np.zeros(3)]))
    np.testing.assert_array_equal(np.isnan(rows), [False, True, True])


# --- the aircraft: the truth is its linearisation along the nominal trajectory ---------------


@pytest.fixture(scope="module")
def aircraft_run(compose):
    from msev_cli.simulate import run

    return run(compose("cases=[adaptive,fixed,open_loop,pid]"))


def test_on_the_aerosonde_the_model_error_is_finite_where_the_parameter_error_is_not(aircraft_run):
    for name in ("adaptive", "fixed", "open_loop"):
        case = aircraft_run.case(name)
        errors = case.arrays["model_error"]
        assert errors.shape == (1200,) and np.isfinite(errors).all(), name
        assert case.metrics["model_error"] == pytest.approx(np.mean(errors[200:]), rel=1e-12)
        assert np.isnan(case.metrics["parameter_error"]) and "parameter_error" not in case.arrays
    pid = aircraft_run.case("pid")
    assert "model_error" not in pid.arrays and "model_error" not in pid.metrics
    # the fixed case holds the prior, an eq. (12) fit of the model aircraft at the start: within
    # a third of the truth (a sign or a unit of the conventions wrong would put it near 2 or far
    # beyond), and growing as the fuel burns away from the model's mass
    fixed = aircraft_run.case("fixed").arrays["model_error"]
    assert 0.2 < fixed.min() and fixed.max() < 0.4 and fixed[-1] > fixed[0]


def linearised_truth(plant, k):
    """SciPy's zero-order hold (cont2discrete) of the true aircraft's Fig. 14 linearisation at
    the nominal sample k, from the elevator command to Z, and its impulse response (dimpulse)."""
    from msev_cli import state as st

    A, B = plant.aircraft.linearize(k * plant.T, plant.nominal.x[k], plant.nominal.u[k],
                                    closed_loop=True)  # fmt: skip
    system = (A, B[:, [st.DE]], np.eye(st.N_STATES)[[st.Z]], np.zeros((1, 1)))
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete(system, plant.T, method="zoh")
    _, (h,) = scipy.signal.dimpulse((Ad, Bd, Cd, Dd, plant.T), n=MARKOV_SAMPLES + 1)
    return Ad, h[1:, 0]


def test_the_truth_is_the_true_aircraft_linearised_and_held_over_a_sample(compose):
    from msev_cli.plant.aircraft.loop import build

    config = compose()
    plant = build(config)
    markov = plant.true_markov(config["samples"], MARKOV_SAMPLES)
    assert markov.shape == (1200, MARKOV_SAMPLES)
    for k in (0, 450, 1199):
        Ad, h = linearised_truth(plant, k)
        np.testing.assert_allclose(markov[k], h, rtol=1e-9, atol=1e-12)
        # Z integrates the vertical speed: Ad has an eigenvalue at 1, and an elevator pulse
        # leaves the altitude changed: the response settles to a constant of the sign of h(1)
        # (Z is down: the elevator's trailing edge down pitches the nose down, and Z grows)
        assert np.isclose(np.abs(np.linalg.eigvals(Ad)).max(), 1.0)
        assert h[0] > 0 and h[-1] > 10 * h[0] and abs(h[-1] - h[-2]) < 0.05 * h[-1]
    # the true aircraft, not the model: heavier by the mismatch, burning fuel
    model = build(compose("mismatch.mass_scale=1.0", "mismatch.mass_rate=0.0"))
    assert not np.array_equal(model.true_markov(1200, MARKOV_SAMPLES)[-1], markov[-1])


def test_the_truth_follows_the_scenarios_events_and_the_servo(compose):
    from msev_cli.plant.aircraft.loop import build
    from msev_cli.plant.aircraft.reference import markov_at

    calm, loss = build(compose()), build(compose("scenario=elevator_loss"))
    before, after = calm.true_markov(1200, MARKOV_SAMPLES), loss.true_markov(1200, MARKOV_SAMPLES)
    # the elevator keeps 0.8 of its effect from t = 300 s, sample 600: y(601) is the first output
    # of the damaged aircraft, and the truth of the steps from 601 on has 0.8 of the first response
    np.testing.assert_array_equal(after[:601], before[:601])
    np.testing.assert_allclose(after[601:, 0] / before[601:, 0], 0.8, rtol=1e-3)
    # a servo's lag in series: the real one changes the response by under 1 %, a fast one not
    k = 300
    point = (k * calm.T, calm.nominal.x[k], calm.nominal.u[k], calm.aircraft.params, calm.T)
    for tau, most in ((0.028, 0.01), (1e-5, 1e-5)):
        servo = markov_at(*point, np.array([1.0, np.inf, tau]), MARKOV_SAMPLES)
        assert 0 < markov_distance(servo, before[k]) < most, tau


def test_the_truth_is_kept_on_disk_under_a_key_of_its_sources(compose, tmp_path):
    from pathlib import Path

    import msev_cli
    from msev_cli.cache import module_sources
    from msev_cli.plant.aircraft import reference
    from msev_cli.plant.aircraft.loop import build

    top = Path(msev_cli.__file__).parent
    found = sorted(str(p.relative_to(top)) for p in module_sources(reference.__file__))
    assert sorted(reference.SOURCES) == found  # the listed sources are those it imports
    plant = build(compose())
    plant.cache_dir = tmp_path
    reference._MEMO.clear()
    first = plant.true_markov(1200, MARKOV_SAMPLES)
    assert len(list(tmp_path.glob("truth-markov-*.npz"))) == 1
    reference._MEMO.clear()
    np.testing.assert_array_equal(plant.true_markov(1200, MARKOV_SAMPLES), first)
