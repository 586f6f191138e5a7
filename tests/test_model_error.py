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
