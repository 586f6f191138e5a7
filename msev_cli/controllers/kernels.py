"""The compiled per-step work of the self-tuning laws that is not an equation of its own.

The equations live in their modules (eq. (12) in :mod:`msev_cli.estimation`, eqs. (4), (5) and (8)
in :mod:`msev_cli.innovations`, eq. (3b) in :func:`msev_cli.controllers.msev.msev_gain`); this
module puts them together for the loop, which calls it at every step of every case, and holds
the compiled single-input form of eq. (3b) that ``msev_gain`` calls. It is imported when a
controller is built, so that validating a configuration does not load numba.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..innovations import MAX_RADIUS, observer_form_into, stabilize_into

__all__ = ["LawArgs", "rebuild_model", "single_input_gain", "state_feedback"]


class LawArgs(NamedTuple):
    """The MSEV law's arguments of the compiled loop
    (:func:`msev_cli.compiled_loop.run_steps`): the estimator, and the arrays of
    :func:`rebuild_model`, :func:`single_input_gain` and :func:`state_feedback`, which the loop
    updates in place.

    Attributes
    ----------
    estimator : msev_cli.estimation.EstimatorArgs
        Eq. (12). (Not imported here: the laws' kernels inline nothing of the estimator's, and
        their cache depends on this module's imports, :mod:`msev_cli.cache`.)
    project_d : bool
        Project D̂ onto the stable polynomials.
    model_theta, phi, psi, gamma, d : ndarray
        As in :func:`rebuild_model`: the estimate the model was built from, (Φ, Ψ, Γ), D̂.
    feedback : bool
        Apply Δu = gain · x̂ (false: the open loop).
    W, S : ndarray
        The weights of eq. (2b), W (n, n) and S (n,).
    U : float
    guard : bool
        The denominator guard is on.
    denominator_min : float
        Its threshold (0 when off): the gain is zero for a model whose denominator of eq. (3b)
        is not above it.
    gain, xhat : ndarray
        The gain M (n,) and the predicted state x̂(k) (n,).
    """

    estimator: tuple
    project_d: bool
    model_theta: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    gamma: np.ndarray
    d: np.ndarray
    feedback: bool
    W: np.ndarray
    S: np.ndarray
    U: float
    guard: bool
    denominator_min: float
    gain: np.ndarray
    xhat: np.ndarray


@numba.njit(cache=True)
def rebuild_model(theta, project_d, model_theta, phi, psi, gamma, d):
    """The observer canonical form (Φ, Ψ, Γ) of the estimate Θ̂ = ``theta``, eqs. (5) and (8), in
    place, when Θ̂ is not the estimate ``model_theta`` it was built from (compiled). With
    ``project_d``, D̂ is first projected onto the stable polynomials
    (:func:`~msev_cli.innovations.stabilize_into`, into ``d``).

    Returns
    -------
    int
        0: Θ̂ equals ``model_theta`` (the model is kept); 1: rebuilt, and ``model_theta`` set to
        Θ̂; 2: rebuilt with D̂ projected.
    """
    m = theta.size
    same = True
    for i in range(m):
        if theta[i] != model_theta[i]:
            same = False
            break
    if same:
        return 0
    n = m // 3
    projected = stabilize_into(theta[2 * n :], MAX_RADIUS, d) if project_d else False
    if not project_d:
        d[:] = theta[2 * n :]
    observer_form_into(theta[:n], theta[n : 2 * n], d, phi, psi, gamma)
    for i in range(m):
        model_theta[i] = theta[i]
    return 2 if projected else 1


@numba.njit(cache=True)
def state_feedback(gain, state):
    """The correction Δu(k) = gain · s(k) of a single-input state-feedback law (compiled; summed in
    index order, so that the compiled loop and the Python one give the same bits)."""
    total = 0.0
    for i in range(gain.size):
        total += gain[i] * state[i]
    return total


@numba.njit(cache=True)
def single_input_gain(phi, psi, W, S, U, gain):
    """Eq. (3b): :func:`~msev_cli.controllers.msev.msev_gain` for one input, into ``gain`` (compiled; it runs at every step of an
    adaptive case): M = −(WΨ + S)ᵀΦ / (ΨᵀWΨ + U + 2ΨᵀS); returns the denominator."""
    n = psi.size
    denom = U
    for i in range(n):
        w_psi = 0.0
        for j in range(n):
            w_psi += W[i, j] * psi[j]
        denom += psi[i] * (w_psi + 2.0 * S[i])
    for j in range(n):
        total = 0.0
        for i in range(n):
            w_psi = 0.0
            for m in range(n):
                w_psi += W[i, m] * psi[m]
            total += (w_psi + S[i]) * phi[i, j]
        gain[j] = -total / denom
    return denom


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
