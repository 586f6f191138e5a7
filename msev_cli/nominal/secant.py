"""The bounded secant iteration of ``method="secant"`` on the signed deflection e(δE), written once
for every plant: its rules as an ask-and-tell step, compiled.

Where e(δE) = Z((k+N)T) − Z_nom((k+N)T) is monotone in δE, the minimiser of e² over [lo, hi] is
the root of e, or the bound nearest to it. From the previous sample's solution the iteration
takes secant steps clipped to the bounds, the first with the previous sample's slope (or, when
that is not usable, a finite difference), and stops when a step is at most ``xatol`` or when it
is clipped onto the bound it starts from. It gives up (the caller falls back to
``method="bounded"``) when the slope is not usable, changes sign (e is not monotone there), a
prediction leaves the plant's domain, or ``maxfun`` evaluations are spent.

The iteration does not evaluate e itself: :func:`secant_start` gives the first point to evaluate,
and :func:`secant_tell`, told e at the point it asked for, gives the next one or the end, and
:func:`secant_result` the best point found. A
plant's driver evaluates its own deflection in between, compiled (the aircraft's
:func:`~msev_cli.plant.aircraft.nominal_kernels.secant_search`) or in Python (JSBSim's, through
:func:`msev_cli.nominal.search.secant_search_cost`), so that both take the same steps and stop
by the same rules, operation for operation.

The state of an iteration is a float array indexed by :data:`A` … :data:`PHASE`.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["ASK", "CONVERGED", "GAVE_UP", "secant_result", "secant_start", "secant_tell"]

#: What :func:`secant_tell` returns: evaluate the point it gives; the iteration converged; it
#: gave up.
ASK, CONVERGED, GAVE_UP = 0, 1, 2

#: The entries of the state: the current point a and e(a), the slope s, the best point and its
#: e, the point asked for, the finite-difference step h, the evaluations told and the phase.
A, EA, SLOPE, BEST, EBEST, ASKED, STEP, EVALS, PHASE = range(9)

#: The phases: the first point asked for, the finite difference's, a secant step's.
_FIRST, _DIFFERENCE, _SECANT = 0.0, 1.0, 2.0


@numba.njit(cache=True)
def secant_start(guess, slope):
    """A new iteration from ``guess`` (rad) with the previous sample's ``slope`` (m/rad; NaN to
    estimate it by a finite difference) (compiled).

    Returns
    -------
    state : ndarray, shape (9,)
        The state, for :func:`secant_tell`.
    point : float
        The first point to evaluate, ``guess``.
    """
    state = np.full(9, np.nan)
    state[SLOPE] = slope
    state[ASKED] = guess
    state[EVALS] = 0.0
    state[PHASE] = _FIRST
    return state, guess


@numba.njit(cache=True)
def secant_tell(state, e, lo, hi, xatol, maxfun):
    """One step of the iteration, told the deflection ``e`` (m; NaN outside the plant's domain)
    at the point it asked for (compiled; the state is updated in place).

    Parameters
    ----------
    state : ndarray, shape (9,)
        From :func:`secant_start`.
    e : float
        The deflection at the last point asked for.
    lo, hi : float
        The elevator bounds (rad).
    xatol : float
        Stop when a step is at most this (rad).
    maxfun : int
        Largest number of evaluations.

    Returns
    -------
    status : int
        :data:`ASK` (evaluate ``point`` and tell), :data:`CONVERGED` or :data:`GAVE_UP`.
    point : float
        The next point to evaluate, for :data:`ASK` (else NaN).
    """
    state[EVALS] += 1.0
    phase = state[PHASE]
    if phase == _FIRST:
        a = state[ASKED]
        state[A], state[EA], state[BEST], state[EBEST] = a, e, a, e
        if not np.isfinite(e):
            return GAVE_UP, np.nan
        s = state[SLOPE]
        if not (np.isfinite(s) and s != 0.0):
            h = 1e-3 if a + 1e-3 <= hi else -1e-3
            state[STEP], state[PHASE] = h, _DIFFERENCE
            state[ASKED] = a + h
            return ASK, a + h
    elif phase == _DIFFERENCE:
        s = (e - state[EA]) / state[STEP]
        if not (np.isfinite(s) and s != 0.0):
            return GAVE_UP, np.nan
        state[SLOPE] = s
    else:  # a secant step from a to b
        a, ea, b, s = state[A], state[EA], state[ASKED], state[SLOPE]
        if not np.isfinite(e):
            return GAVE_UP, np.nan
        if abs(e) <= abs(state[EBEST]):
            state[BEST], state[EBEST] = b, e
        if abs(b - a) <= xatol:
            return CONVERGED, np.nan
        s_new = (e - ea) / (b - a)
        if not np.isfinite(s_new) or s_new == 0.0 or s_new * s < 0.0:
            return GAVE_UP, np.nan
        state[SLOPE], state[A], state[EA] = s_new, b, e
    if not state[EVALS] < maxfun:
        return GAVE_UP, np.nan
    a = state[A]
    b = min(max(a - state[EA] / state[SLOPE], lo), hi)
    if b == a:  # clipped onto the bound it starts from: the root lies beyond it
        return CONVERGED, np.nan
    state[ASKED], state[PHASE] = b, _SECANT
    return ASK, b


@numba.njit(cache=True)
def secant_result(state):
    """The best point of an iteration that ended (compiled): the one of least |e| that it
    evaluated, the solution when it converged (before the snap to a bound).

    Returns
    -------
    de, f : float
        The point (rad) and its cost e² (m²).
    nfev : int
        The evaluations told.
    slope : float
        The last secant slope (m/rad), the next sample's first slope when it converged.
    """
    e = state[EBEST]
    return state[BEST], e * e, int(state[EVALS]), state[SLOPE]
