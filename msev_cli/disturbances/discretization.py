"""Exact sampling of a linear filter driven by continuous white noise, and its stationary covariance.

A forming filter dx = A x dt + B dW, y = C x, with white noise of two-sided intensity q, is sampled
exactly (:func:`discretize`, Van Loan's method): zero-order hold is not involved because the input
is white noise, so the state transition is ``expm(A T)`` and the process-noise covariance is the
exact integral. The sampled output then has the continuous process's variance for every sampling
period T. :func:`stationary_covariance` is the state covariance of the continuous process (the
gust generator starts from it), :func:`psd_factor` a factor G with G Gᵀ = Q.

SciPy is imported inside the functions that use it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["discretize", "psd_factor", "stationary_covariance"]


def discretize(A, B, C, D, T, intensity=1.0):
    """Exact discretisation of dx = A x dt + B dW (white noise of two-sided intensity q), y = C x.

    Van Loan (1978): with M = [[−A, B q Bᵀ], [0, Aᵀ]] T and F = expm(M), the transition is
    A_d = F₂₂ᵀ = expm(A T) and the process-noise covariance is
    Q_d = ∫₀ᵀ e^{Aτ} B q Bᵀ e^{Aᵀτ} dτ = A_d F₁₂. The samples x(kT) then satisfy exactly
    x(k+1) = A_d x(k) + G w(k), w(k) ~ N(0, I), with G Gᵀ = Q_d.

    Parameters
    ----------
    A, B, C, D : array_like
        Continuous state-space model; D must be zero (white noise through a feedthrough has
        infinite variance).
    T : float
        Sampling period, s, > 0.
    intensity : float or array_like
        Two-sided spectral intensity q of the white noise (scalar, or a matrix for several inputs).

    Returns
    -------
    Ad, G, C, D : numpy.ndarray
        G is the lower Cholesky factor of Q_d (a symmetric eigen-factor if Q_d is numerically
        singular, as for very slow filters with a short T), see :func:`psd_factor`.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    if np.any(D != 0.0):
        raise ValueError("D must be zero: white noise through a feedthrough has infinite variance")
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"T must be finite and > 0, got {T!r}")
    from scipy.linalg import expm

    n = A.shape[0]
    M = np.block([[-A, _noise_input(B, intensity)], [np.zeros((n, n)), A.T]]) * T
    F = expm(M)
    Ad = F[n:, n:].T
    Qd = Ad @ F[:n, n:]
    return Ad, psd_factor(0.5 * (Qd + Qd.T)), C, D


def stationary_covariance(A, B, intensity=1.0):
    """Stationary state covariance P of dx = A x dt + B dW: A P + P Aᵀ + B q Bᵀ = 0.

    Parameters
    ----------
    A, B : numpy.ndarray
        A stable (n, n), B (n, m).
    intensity : float or array_like
        Two-sided intensity q of the white noise, as in :func:`discretize`.

    Returns
    -------
    numpy.ndarray
        P, (n, n) (continuous Lyapunov equation). The output covariance is C P Cᵀ.
    """
    from scipy.linalg import solve_continuous_lyapunov

    return solve_continuous_lyapunov(A, -_noise_input(B, intensity))


def psd_factor(Q):
    """A factor G with G Gᵀ = Q for a symmetric positive semi-definite Q.

    The lower Cholesky factor; if Q is numerically singular, the eigen-factor V √Λ with the
    negative rounding errors of Λ set to zero.
    """
    try:
        return np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(Q)
        return V * np.sqrt(np.clip(lam, 0.0, None))[None, :]


def _noise_input(B, intensity):
    """B q Bᵀ for a scalar q (independent inputs of equal intensity) or an intensity matrix q."""
    q = np.asarray(intensity, dtype=float)
    return (float(q) * B @ B.T) if q.ndim == 0 or q.size == 1 else B @ np.atleast_2d(q) @ B.T
