"""The compiled objective of eq. (31): hold δE over N samples, return the deflection of Z.

Every function here is ``numba.njit(cache=True)``; they call the plant's compiled
:func:`msev_cli.plant.aircraft.integrate.step` and the trajectory's compiled
:func:`msev_cli.trajectory.path.z_nom_eval`, so that one cost evaluation runs without Python.

Argument order. The prediction :func:`predict` is a multi-sample step of the plant and takes the
plant's order ``(t, x, u, params, T, n_sub)`` (see :mod:`msev_cli.plant.aircraft.integrate`), then the
horizon. The objectives are functions of δE for an optimiser, so they take δE first, as SciPy's
objectives ``f(x, *args)`` do, and then the same *prediction arguments* ``(t0, x0, params, T,
n_sub, horizon)`` followed by the trajectory ``(table, mode)``. The searches take their own
settings first and then those arguments, in that order.
"""

from __future__ import annotations

import numba
import numpy as np

from ... import state as _st
from ...nominal.search import PENALTY
from ...nominal.secant import ASK, CONVERGED, secant_result, secant_start, secant_tell
from ...trajectory.path import z_nom_eval
from . import integrate as _integrate

__all__ = ["PENALTY", "deflection", "deflection_cost", "predict", "secant_search", "snap_to_bound"]


@numba.njit(cache=True)
def predict(t0, x0, de, params, T, n_sub, horizon):
    """The prediction of eq. (31): ``horizon`` samples from ``x0`` with δE = ``de`` held and
    δA = δR = 0, no wind (compiled).

    Parameters
    ----------
    t0 : float
        Time of ``x0`` (s), kT.
    x0 : ndarray, shape (12,)
        The nominal state x(kT).
    de : float
        Elevator deflection (rad), held over the horizon.
    params : ndarray
        The aircraft's parameter vector.
    T : float
        Sampling period (s).
    n_sub : int
        Steps of the plant's integrator per period.
    horizon : int
        N.

    Returns
    -------
    ndarray, shape (12,)
        The state at ``t0 + horizon*T``, or NaNs if a step leaves the plant's domain.
    """
    u = np.zeros(3)
    u[_st.DE] = de
    wind = np.zeros(3)
    x = x0.copy()
    for j in range(horizon):
        x = _integrate.step(t0 + j * T, x, u, params, wind, T, n_sub)
        if _integrate.domain_error(x, params) != 0:
            x[:] = np.nan
            return x
    return x


@numba.njit(cache=True)
def deflection(de, t0, x0, params, T, n_sub, horizon, table, mode):
    """The signed deflection Z((k+N)T) − Z_nom((k+N)T) (m) of holding δE = ``de`` (compiled).

    Arguments as :func:`deflection_cost`; NaN if the prediction leaves the plant's domain.
    """
    x = predict(t0, x0, de, params, T, n_sub, horizon)
    z = x[_st.Z]
    if not np.isfinite(z):
        return np.nan
    return z - z_nom_eval(table, mode, x[_st.X], t0 + horizon * T)


@numba.njit(cache=True)
def deflection_cost(de, t0, x0, params, T, n_sub, horizon, table, mode):
    """Eq. (31): the cost [Z((k+N)T) − Z_nom((k+N)T)]² of holding δE = ``de`` from ``x0`` (compiled).

    Parameters
    ----------
    de : float
        Candidate elevator deflection (rad), held over ``horizon`` samples.
    t0 : float
        kT (s).
    x0 : ndarray, shape (12,)
        Nominal state at ``t0`` = kT.
    params : ndarray
        The aircraft's parameter vector.
    T : float
        Sampling period (s).
    n_sub : int
        Steps of the plant's integrator per period of the prediction.
    horizon : int
        N.
    table, mode
        The trajectory, from :meth:`msev_cli.trajectory.Trajectory.table` and ``.mode``.

    Returns
    -------
    float
        The squared deflection (m²), or :data:`PENALTY` if the prediction leaves the domain.
    """
    e = deflection(de, t0, x0, params, T, n_sub, horizon, table, mode)
    if not np.isfinite(e):
        return PENALTY
    return e * e


@numba.njit(cache=True)
def snap_to_bound(de, f, lo, hi, snap, t0, x0, params, T, n_sub, horizon, table, mode):
    """Replace a solution of eq. (31) within ``snap`` of a bound by the bound when that is no
    worse, so that "on a bound" is exact (compiled).

    Parameters
    ----------
    de, f : float
        The solution (rad) and its cost (m²).
    lo, hi : float
        The elevator bounds (rad).
    snap : float
        Distance (rad) within which a bound is tried.
    t0, x0, params, T, n_sub, horizon, table, mode
        As in :func:`deflection_cost`.

    Returns
    -------
    de, f : float
        The solution, possibly the bound, and its cost.
    nfev : int
        Cost evaluations spent (0, 1 or 2).
    """
    n = 0
    for bound in (lo, hi):
        if abs(de - bound) <= snap and de != bound:
            fb = deflection_cost(bound, t0, x0, params, T, n_sub, horizon, table, mode)
            n += 1
            if fb <= f:
                de = bound
                f = fb
    return de, f, n


@numba.njit(cache=True)
def secant_search(
    guess, slope, lo, hi, xatol, maxfun, snap, t0, x0, params, T, n_sub, horizon, table, mode
):  # fmt: skip
    """Eq. (31) at one sample by the bounded secant iteration on the signed deflection (compiled).

    The iteration of :mod:`msev_cli.nominal.secant` (:func:`~msev_cli.nominal.secant.secant_tell`)
    on :func:`deflection`: from ``guess``, secant steps clipped to the bounds, the first with
    ``slope``, until a step is at most ``xatol`` or is clipped onto the bound it starts from. It
    gives up (``converged`` false; the caller falls back to the bounded method) when the slope is
    not usable, changes sign (e is not monotone there), a prediction leaves the domain, or
    ``maxfun`` is reached.

    Parameters
    ----------
    guess : float
        Starting point (rad): the previous sample's solution.
    slope : float
        de/dδE (m/rad) at the previous sample; NaN to estimate it by a finite difference.
    lo, hi : float
        The elevator bounds (rad).
    xatol : float
        Stop when a step is at most this (rad).
    maxfun : int
        Largest number of evaluations.
    snap : float
        As in :func:`snap_to_bound`, applied to the solution.
    t0, x0, params, T, n_sub, horizon, table, mode
        As in :func:`deflection_cost`.

    Returns
    -------
    de, f : float
        The elevator (rad) and its cost e² (m²).
    nfev : int
        Evaluations. None left the domain: the iteration gives up at the first that does.
    slope : float
        The last secant slope (m/rad), the next sample's first slope.
    converged : bool
        False when the iteration gave up; ``de``, ``f`` are then not a solution.
    """
    state, de = secant_start(guess, slope)
    status = ASK
    while status == ASK:
        e = deflection(de, t0, x0, params, T, n_sub, horizon, table, mode)
        status, de = secant_tell(state, e, lo, hi, xatol, maxfun)
    best, f, n, s = secant_result(state)
    if status != CONVERGED:
        return best, f, n, np.nan, False
    de, f, n3 = snap_to_bound(best, f, lo, hi, snap, t0, x0, params, T, n_sub, horizon, table, mode)
    return de, f, n + n3, s, True


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
