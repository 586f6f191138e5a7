"""The model error: how far an estimated ARMAX model is from a linear truth, by their impulse
responses (issue 22 §5; docs/model.md, the health of the adaptive loop).

The parameter error ‖Θ̂ − Θ‖/‖Θ‖ needs a true Θ of the model's own order, which only the ARMAX
test plant has. The model error needs only the truth's input-output behaviour: with h(j) the
Markov parameters (the impulse response) of the true plant from the input deviation to the output
deviation and ĥ(j) those of the estimated B̂(q⁻¹)/Â(q⁻¹),

    model_error = ‖ĥ − h‖₂ / ‖h‖₂  over j = 1 … M,

the relative ℓ2 distance of the first M = :data:`MARKOV_SAMPLES` Markov parameters. It compares
models of any orders (the aircraft's linearisation has 12 states, the model n), as the impulse
response describes a linear system whatever its realisation (Ljung, *System Identification:
Theory for the User*, 2nd ed., 1999, §2.1, where the impulse response g(k) is the system's
description, and ch. 16, where models are validated by comparing their impulse and frequency
responses). A finite M and not the H2 norm of the difference: the aircraft's elevator-to-altitude
response has a pole at z = 1 (the altitude integrates the vertical speed), so its impulse
response tends to a constant and its H2 norm is infinite, while the first M samples are finite.

Only B̂/Â is compared, not the noise model D̂: the measure is that of the deterministic part, the
one the control law acts through. The functions are vectorised over the steps of a case and load
neither numba nor SciPy.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MARKOV_SAMPLES",
    "armax_markov",
    "discrete_markov",
    "markov_distance",
    "model_errors",
]

#: M, the Markov parameters compared: 20 samples, 10 s at the aircraft's T = 0.5 s, two to four
#: of the Aerosonde's dominant time constants along the default trajectory (2.2-4.8 s, Fig. 14),
#: so that the comparison covers the response the law acts on and its settling; at the ARMAX test
#: plant's poles (|z| = 0.84) the response has fallen to 3 % of its peak by then.
MARKOV_SAMPLES = 20


def armax_markov(theta, order, length=MARKOV_SAMPLES):
    """The first ``length`` Markov parameters h(1) … h(length) of B(q⁻¹)/A(q⁻¹) (eq. 7).

    The impulse response of A(q⁻¹)y(k) = B(q⁻¹)u(k), B = b₁q⁻¹ + … + bₙq⁻ⁿ: h(0) = 0 and
    h(j) = b_j − a₁h(j−1) − … − aₙh(j−n) (b_j = 0 for j > n, h(i) = 0 for i ≤ 0).

    Parameters
    ----------
    theta : array_like, shape (≥ 2n,) or (K, ≥ 2n)
        [a₁ … aₙ, b₁ … bₙ, …] (Θ of eq. 10: what follows b is not read), or one row per step.
    order : int
        n.
    length : int
        M.

    Returns
    -------
    ndarray, shape (M,) or (K, M)
        NaN in a row whose a or b is not finite.
    """
    rows = np.atleast_2d(np.asarray(theta, dtype=float))
    a, b = rows[:, :order], rows[:, order : 2 * order]
    h = np.zeros((len(rows), int(length)))
    for j in range(int(length)):  # column j is h(j + 1)
        value = b[:, j].copy() if j < order else np.zeros(len(rows))
        for i in range(min(j, order)):
            value -= a[:, i] * h[:, j - 1 - i]
        h[:, j] = value
    h[~np.all(np.isfinite(rows[:, : 2 * order]), axis=1)] = np.nan
    return h[0] if np.ndim(theta) == 1 else h


def discrete_markov(Ad, bd, c, length=MARKOV_SAMPLES):
    """The first ``length`` Markov parameters h(j) = c·Ad^(j−1)·bd, j = 1 … M, of the discrete
    system x(k+1) = Ad·x(k) + bd·u(k), y(k) = c·x(k) (no direct term: h(0) = 0).

    Parameters
    ----------
    Ad : array_like, shape (m, m)
    bd, c : array_like, shape (m,)
    length : int
        M.

    Returns
    -------
    ndarray, shape (M,)
    """
    Ad = np.asarray(Ad, dtype=float)
    v = np.asarray(bd, dtype=float).reshape(-1)
    c = np.asarray(c, dtype=float).reshape(-1)
    h = np.empty(int(length))
    for j in range(int(length)):
        h[j] = c @ v
        v = Ad @ v
    return h


def markov_distance(estimate, truth):
    """‖ĥ − h‖₂ / ‖h‖₂ per row: the relative ℓ2 distance of two sets of Markov parameters.

    Parameters
    ----------
    estimate, truth : array_like, shape (M,) or (K, M)
        ĥ and h, broadcast against each other.

    Returns
    -------
    float or ndarray, shape (K,)
        NaN where a row of either is not finite or h is zero.
    """
    estimate, truth = np.asarray(estimate, dtype=float), np.asarray(truth, dtype=float)
    scale = np.linalg.norm(truth, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.linalg.norm(estimate - truth, axis=-1) / scale
    out = np.where(scale > 0.0, out, np.nan)
    return float(out) if out.ndim == 0 else out


def model_errors(theta, order, markov_true):
    """The model error at every step: :func:`markov_distance` of B̂/Â of Θ̂(k)
    (:func:`armax_markov`) from the truth's Markov parameters in force at step k.

    Parameters
    ----------
    theta : array_like, shape (K, 3n)
        Θ̂(k) of a case.
    order : int
        n.
    markov_true : array_like, shape (K, M) or (M,)
        The truth's h(1) … h(M) at each step (or one set for every step).

    Returns
    -------
    ndarray, shape (K,)
    """
    truth = np.asarray(markov_true, dtype=float)
    return markov_distance(armax_markov(np.atleast_2d(theta), order, truth.shape[-1]), truth)
