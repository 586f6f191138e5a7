"""Z_nom along the waypoints: the PCHIP interpolant, its compiled evaluation, the initial state.

See :mod:`msev_cli.trajectory` for the model. :func:`z_nom_eval` is the compiled Z_nom that the
objective of eq. (31) (:mod:`msev_cli.plant.aircraft.nominal_kernels`) calls; :class:`Trajectory` holds the
waypoints, builds the interpolant's table for it and evaluates Z_nom from Python.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numba
import numpy as np

from .settings import load_config, validate

__all__ = ["ALONG_TIME", "ALONG_X", "Trajectory", "load", "pchip_slopes", "z_nom_eval"]

#: ``Trajectory.mode`` for the compiled evaluation: Z_nom at the aircraft's X, or at the time t.
ALONG_X = 0
ALONG_TIME = 1


def pchip_slopes(x, y):
    """Slopes of the monotone piecewise-cubic Hermite interpolant through ``(x, y)``.

    Interior slopes are those of :class:`scipy.interpolate.PchipInterpolator` (Fritsch and
    Carlson: the weighted harmonic mean of the neighbouring secants, zero at a local extremum). The
    two end slopes are zero: the profile starts and ends level. (The evaluation,
    :func:`hermite_eval`, is compiled because the objective of eq. (31) calls it.)

    Parameters
    ----------
    x : array_like, shape (n,)
        Strictly increasing abscissae.
    y : array_like, shape (n,)
        Ordinates.

    Returns
    -------
    numpy.ndarray, shape (n,)
        dy/dx at each point.
    """
    from scipy.interpolate import PchipInterpolator

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    m = PchipInterpolator(x, y).derivative()(x)
    m[0] = m[-1] = 0.0
    return m


@numba.njit(cache=True)
def hermite_eval(xb, yb, mb, s):
    """Evaluate the clamped cubic Hermite interpolant at one point ``s`` (compiled).

    Below ``xb[0]`` and above ``xb[-1]`` the end value is held.
    """
    n = xb.shape[0]
    if s <= xb[0]:
        return yb[0]
    if s >= xb[n - 1]:
        return yb[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xb[mid] <= s:
            lo = mid
        else:
            hi = mid
    h = xb[hi] - xb[lo]
    tt = (s - xb[lo]) / h
    t2 = tt * tt
    t3 = t2 * tt
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + tt
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    return h00 * yb[lo] + h10 * h * mb[lo] + h01 * yb[hi] + h11 * h * mb[hi]


@numba.njit(cache=True)
def z_nom_eval(table, mode, x, t):
    """Compiled Z_nom for the objective of eq. (31), ``Z_nom(X)`` or ``Z_nom(t)``.

    Parameters
    ----------
    table : ndarray, shape (3, n)
        From :meth:`Trajectory.table`: knots (X in m, or t in s), Z = -h (m) and dZ/d(knot).
    mode : int
        ``ALONG_X`` (0): evaluate at the aircraft's ``x``; ``ALONG_TIME`` (1): at the time ``t``.
    x : float
        The aircraft's X (m).
    t : float
        Time (s) since the start of the trajectory.

    Returns
    -------
    float
        Z_nom (m, down).
    """
    if mode == ALONG_X:
        s = x
    else:
        s = t
    return hermite_eval(table[0], table[1], table[2], s)


@dataclass(frozen=True)
class Trajectory:
    """A nominal trajectory: waypoints ``(X, h)`` with a smooth, level-ended interpolant.

    Build it with :meth:`from_config` from a validated section, or with :func:`load`.
    ``Z_nom`` is down-positive (NED): ``Z_nom = -h``.

    Attributes
    ----------
    name : str
        The profile's name.
    along : str
        ``"x"``: ``Z_nom`` is a function of the aircraft's X; ``"time"``: a function of t.
    x_points, altitude_points : ndarray
        Waypoint X (m) and altitude h (m).
    airspeed : float
        Trim airspeed of the initial state (m/s); also the path speed when ``along == "time"``.
    altitude0 : float
        Altitude of the initial state (m).
    samples : int
        Default number of samples K for this trajectory.
    config : dict
        The validated configuration section (the cache key uses it).
    """

    name: str
    along: str
    x_points: np.ndarray
    altitude_points: np.ndarray
    airspeed: float
    altitude0: float
    samples: int
    config: dict

    @classmethod
    def from_config(cls, section):
        """Build a trajectory from a validated ``trajectory`` section, which is trusted, not
        checked again.

        Parameters
        ----------
        section : Mapping
            As :func:`msev_cli.trajectory.validate` returns it (the run schema validates it
            once); a copy becomes :attr:`config`.
        """
        cfg = copy.deepcopy(dict(section))
        pts = np.asarray(cfg["waypoints"], dtype=float)
        return cls(
            name=cfg["name"],
            along=cfg["along"],
            x_points=pts[:, 0].copy(),
            altitude_points=pts[:, 1].copy(),
            airspeed=cfg["airspeed"],
            altitude0=cfg["altitude0"],
            samples=cfg["samples"],
            config=cfg,
        )

    @property
    def x0(self):
        """X (m) of the initial state: the first waypoint."""
        return float(self.x_points[0])

    @property
    def mode(self):
        """``ALONG_X`` (0) or ``ALONG_TIME`` (1), for the compiled objective."""
        return ALONG_X if self.along == "x" else ALONG_TIME

    def table(self):
        """The interpolant as a (3, n) float64 array for :func:`z_nom_eval`.

        Rows are the knots, Z = -h at the knots and dZ/d(knot). With ``along == "time"`` the knots
        are times ``(X - X0) / airspeed`` and the slopes are per second, so the same compiled
        evaluator serves both modes.
        """
        z = -self.altitude_points
        if self.along == "x":
            knots = self.x_points
        else:
            knots = (self.x_points - self.x0) / self.airspeed
        slopes = pchip_slopes(knots, z)
        return np.ascontiguousarray(np.vstack([knots, z, slopes]), dtype=np.float64)

    def z_nom(self, x_or_t):
        """Nominal Z (m, down), vectorised.

        Parameters
        ----------
        x_or_t : float or array_like
            The aircraft's X (m) if ``along == "x"``, the time t (s) if ``along == "time"``.

        Returns
        -------
        float or ndarray
            ``Z_nom``, same shape as the input.
        """
        tab = self.table()
        return _eval_many(tab[0], tab[1], tab[2], x_or_t)

    def z_nom_state(self, x, t):
        """``Z_nom`` for states ``x`` (..., 12) at times ``t`` (...), whatever ``along`` is: the
        Z_nom((k+N)T) of eq. (31) at the state reached at (k+N)T.

        Parameters
        ----------
        x : array_like, shape (..., 12)
            Aircraft states (eq. 29 order); only X is read, and only with ``along == "x"``.
        t : float or array_like, shape (...)
            Their times (s); only read with ``along == "time"``.

        Returns
        -------
        float or ndarray, shape (...)
        """
        from .. import state as st  # the aircraft's state indices

        x = np.asarray(x, dtype=float)
        return self.z_nom(x[..., st.X] if self.along == "x" else np.asarray(t, dtype=float))

    def initial_trim(self, aircraft):
        """The initial state: trimmed level flight at ``airspeed`` and ``altitude0``, placed at
        the first waypoint, and the trim it came from.

        Parameters
        ----------
        aircraft : msev_cli.plant.Aircraft
            Anything with ``trim(airspeed, altitude, gamma=0.0)`` returning an object with ``.x``.

        Returns
        -------
        x0 : ndarray, shape (12,)
            x = [u, v, w, p, q, r, φ, ψ, θ, X, Y, Z] with X = X0, Y = 0, Z = -altitude0.
        trim : TrimResult
            Its ``.u`` holds the trim elevator, the nominal search's first starting point.
        """
        from .. import state as st

        trim = aircraft.trim(self.airspeed, self.altitude0, gamma=0.0)
        x = np.array(trim.x, dtype=np.float64).copy()
        x[st.X] = self.x0
        x[st.Y] = 0.0
        x[st.Z] = -self.altitude0
        return x, trim


def load(name="paper", **overrides):
    """The trajectory of ``conf/trajectory/{name}.yaml`` with top-level keys replaced by
    ``overrides``, validated: the entry point for plain arguments (a notebook, a test).

    Examples
    --------
    >>> traj = load("short", along="time")
    """
    return Trajectory.from_config(validate(load_config(name, **overrides)))


@numba.njit(cache=True)
def _hermite_many(xb, yb, mb, s):
    out = np.empty_like(s)
    for i in range(s.shape[0]):
        out[i] = hermite_eval(xb, yb, mb, s[i])
    return out


def _eval_many(xb, yb, mb, s):
    arr = np.asarray(s, dtype=np.float64)
    out = _hermite_many(xb, yb, mb, np.ascontiguousarray(arr.ravel()))
    if arr.ndim == 0:
        return float(out[0])
    return out.reshape(arr.shape)


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
