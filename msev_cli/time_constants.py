"""Time constant of the dominant longitudinal mode, for Fig. 14.

Both functions use one definition, so that the 12th-order linearised model and the estimated
ARMAX model are compared like with like:

- A mode is a continuous eigenvalue ``lambda`` (for the ARMAX model, ``lambda = ln(z) / T`` of a
  discrete pole ``z``, so ``|z| = exp(Re(lambda) T)``).
- Modes with ``|lambda| < zero_tol`` are integrators (``X, Y, Z, psi`` of the bare airframe, and
  the ``Z`` integrator that an ARMAX model of ``Z`` estimates near ``z = 1``): they are excluded.
- For the linearised model, only the modes that ``delta_E`` excites in ``Z`` count: mode ``i``
  with right and left eigenvectors ``v_i``, ``w_i`` (``W = V^-1``) has residue
  ``r_i = (c v_i)(w_i b)`` in ``G(s) = c (sI - A)^-1 b = sum_i r_i / (s - lambda_i)`` from
  ``b = B[:, DE]`` to ``c = e_Z``: ``|r_i|`` is the amplitude of mode ``i`` in the impulse
  response of ``Z`` to ``delta_E``. Modes with ``|r_i|`` below ``residue_tol`` (default 1e-3)
  times the largest ``|r_j|`` of the non-integrator modes are not excited (uncontrollable from
  ``delta_E`` or unobservable in ``Z``). This removes the lateral-directional modes: in
  symmetric flight they are exactly decoupled (``|r_i| ~ 1e-30``); with the propeller torque the
  trim has a small sideslip and they couple weakly (``|r_i|`` up to 2e-5 of the phugoid's at
  the 25 m/s trim), while the short period, the weakest longitudinal mode in ``Z``, has 9e-3 to
  5e-2. The ARMAX model is itself the ``delta_E -> Z`` model, so all its poles count.
- Among the remaining modes, the dominant one is the slowest decaying: the largest
  ``Re(lambda)``, i.e. the largest ``|z|``. Its time constant is ``tau = -1 / Re(lambda)``
  ``= -T / ln|z|``.
- A dominant mode that does not decay (``Re(lambda) >= 0``, ``|z| >= 1``) has ``tau = inf``.
  If no mode is left, the result is ``nan``.
"""

import numpy as np

from .state import DE, Z

__all__ = [
    "DEFAULT_RESIDUE_TOL",
    "DEFAULT_ZERO_TOL",
    "armax_poles",
    "armax_time_constant",
    "dominant_time_constant_continuous",
    "longitudinal_modes",
]

#: |lambda| below this [rad/s] is an integrator. An estimated ARMAX model of Z never puts its
#: altitude integrator exactly at z = 1 (measured on the default experiment: 0.99 < z < 1.008,
#: i.e. |lambda| up to 0.016 rad/s), so the tolerance is 0.02 rad/s: time constants above 50 s
#: count as the integrator. The linearised model's slowest non-integrator mode is at about
#: 0.2 rad/s along the default trajectory, well clear of it.
DEFAULT_ZERO_TOL = 0.02
DEFAULT_RESIDUE_TOL = 1e-3


def _tau(re_lambda):
    return np.inf if re_lambda >= 0.0 else -1.0 / re_lambda


def longitudinal_modes(
    A,
    B=None,
    *,
    input_index=DE,
    output_index=Z,
    zero_tol=DEFAULT_ZERO_TOL,
    residue_tol=DEFAULT_RESIDUE_TOL,
):
    """Eigenvalues of ``A`` that ``delta_E`` excites in ``Z``, integrators excluded.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Continuous state matrix.
    B : array_like, shape (n, m) or (n,), optional
        Input matrix; column ``input_index`` is used when 2-D. Without ``B`` every mode that
        ``Z`` observes counts.
    input_index, output_index : int
        Input (default ``DE``) and output state (default ``Z``).
    zero_tol : float
        Modes with ``|lambda| < zero_tol`` [rad/s] are integrators and excluded.
    residue_tol : float
        Relative residue ``|r_i| / max_j |r_j|`` below which a mode counts as not excited.

    Returns
    -------
    ndarray of complex
        The retained eigenvalues, sorted by decreasing real part (dominant first).
    """
    A = np.asarray(A, dtype=float)
    lam, vecs = np.linalg.eig(A)
    keep = np.abs(lam) >= zero_tol
    c_v = vecs[output_index, :]
    if B is None:
        weight = np.abs(c_v)
    else:
        b = np.asarray(B, dtype=float)
        b = b[:, input_index] if b.ndim == 2 else b
        w_b = np.linalg.solve(vecs, b.astype(complex))
        weight = np.abs(c_v * w_b)
    weight = np.where(keep, weight, 0.0)
    if not np.any(keep) or weight.max() == 0.0:
        return np.array([], dtype=complex)
    keep &= weight >= residue_tol * weight.max()
    out = lam[keep]
    return out[np.argsort(-out.real, kind="stable")]


def dominant_time_constant_continuous(
    A,
    B=None,
    *,
    input_index=DE,
    output_index=Z,
    zero_tol=DEFAULT_ZERO_TOL,
    residue_tol=DEFAULT_RESIDUE_TOL,
    return_eigenvalue=False,
):
    """Time constant ``tau = -1 / Re(lambda)`` [s] of the dominant longitudinal mode of ``A``.

    See the module docstring for the definition; the parameters are those of
    :func:`longitudinal_modes`.

    Returns
    -------
    tau : float
        ``inf`` when the dominant mode does not decay, ``nan`` when no mode is retained.
    eigenvalue : complex
        Only with ``return_eigenvalue=True``: the dominant eigenvalue (``nan`` if none).
    """
    modes = longitudinal_modes(
        A,
        B,
        input_index=input_index,
        output_index=output_index,
        zero_tol=zero_tol,
        residue_tol=residue_tol,
    )
    if modes.size == 0:
        return (np.nan, complex(np.nan)) if return_eigenvalue else np.nan
    tau = _tau(float(modes[0].real))
    return (tau, complex(modes[0])) if return_eigenvalue else tau


def armax_poles(a):
    """Discrete poles of ``A(q^-1) = 1 + a1 q^-1 + ... + an q^-n`` (eq. 7): roots of
    ``z^n + a1 z^(n-1) + ... + an``, the eigenvalues of its companion matrix (as in
    :func:`numpy.roots`).

    ``a`` of shape (n,) gives n poles; ``a`` of shape (K, n) gives (K, n), one row per
    polynomial, in one batched eigenvalue call.
    """
    a = np.asarray(a, dtype=float)
    rows = np.atleast_2d(a)
    K, n = rows.shape
    if n == 0:
        z = np.zeros((K, 0))
    else:
        companion = np.zeros((K, n, n))
        companion[:, 0, :] = -rows
        companion[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        z = np.linalg.eigvals(companion)
    return z[0] if a.ndim < 2 else z


def armax_time_constant(a, T, *, zero_tol=DEFAULT_ZERO_TOL, return_pole=False):
    """Time constant ``tau = -T / ln|z|`` [s] of the dominant pole of an ARMAX A polynomial.

    Parameters
    ----------
    a : array_like, shape (n,) or (K, n)
        ``[a1, ..., an]`` of ``A(q^-1)`` in eq. (7); a 2-D array gives the time constant of
        every row (one per sample of an estimate), and a row with a non-finite entry gives NaN.
    T : float
        Sampling period [s].
    zero_tol : float
        Poles with ``|ln(z) / T| < zero_tol`` [rad/s] (``z`` near 1) are integrators and
        excluded, as in :func:`dominant_time_constant_continuous`. Poles at ``z = 0`` have no
        continuous counterpart (infinitely fast) and are excluded too.
    return_pole : bool
        Also return the dominant pole.

    Returns
    -------
    tau : float or ndarray, shape (K,)
        ``inf`` when the dominant pole has ``|z| >= 1`` (it does not decay), ``nan`` when no pole
        is left.
    pole : complex or ndarray
        Only with ``return_pole=True``.
    """
    if not T > 0:
        from .errors import ConfigError

        raise ConfigError("T", T, "sampling period must be > 0 s")
    a = np.asarray(a, dtype=float)
    rows = np.atleast_2d(a)
    tau = np.full(rows.shape[0], np.nan)
    pole = np.full(rows.shape[0], complex(np.nan))
    ok = np.all(np.isfinite(rows), axis=1)
    # the poles of each run of equal rows once (a held estimate repeats one row K times)
    finite = rows[ok]
    new = np.ones(len(finite), dtype=bool)
    new[1:] = np.any(finite[1:] != finite[:-1], axis=1)
    z = armax_poles(finite[new]).astype(complex)[np.cumsum(new) - 1]
    if z.size:
        mag = np.abs(z)
        with np.errstate(divide="ignore", invalid="ignore"):  # z = 0 is excluded by mag > 0
            keep = (mag > 0.0) & (np.abs(np.log(z) / T) >= zero_tol)
        found = keep.any(axis=1)
        rows_ok = np.arange(len(z))
        dom = np.argmax(np.where(keep, mag, -1.0), axis=1)
        m = mag[rows_ok, dom]
        with np.errstate(divide="ignore"):
            t = np.where(m >= 1.0, np.inf, -T / np.log(m))
        where = np.flatnonzero(ok)[found]
        tau[where] = t[found]
        pole[where] = z[rows_ok, dom][found]
    if a.ndim < 2:
        tau, pole = float(tau[0]), complex(pole[0])
    return (tau, pole) if return_pole else tau
