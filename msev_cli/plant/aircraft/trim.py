"""Trim: steady wings-level flight at a given airspeed, altitude and flight-path angle.

Two formulations, both wings level (``phi = psi = 0``, ``p = q = r = 0``):

``method="exact"`` (default): a true equilibrium. Unknowns ``z = [alpha, beta, delta_e, delta_t, delta_a, delta_r]``; fixed ``phi = psi = 0``,
``p = q = r = 0``, ``X = Y = 0``, ``Z = -altitude``, ``Va = airspeed`` and
``theta = alpha + asin(sin(gamma) / cos(beta))``, so that ``-dZ/dt = Va sin(gamma)`` exactly.
Equations: ``u' = v' = w' = p' = q' = r' = 0`` of the bare airframe (six equations, six
unknowns), solved by :func:`scipy.optimize.root` to round-off. The Euler-angle and position
rates are then those of straight flight by construction.

The propeller torque rolls the aircraft; wings level, it is balanced by a small aileron and rudder
deflection and a small sideslip. With ``torque: false`` the trim is symmetric
(``beta = delta_a = delta_r = 0``).

``method="least_squares"``: the formulation of Beard & McLain's companion code, which produced the
published trim. It imposes ``v = 0`` (no sideslip) as well, so the three lateral equations
``v' = p' = r' = 0`` have only ``delta_a`` and ``delta_r`` left and cannot all hold; the
unknowns ``[alpha, theta, delta_e, delta_t, delta_a, delta_r]`` minimise
``|Z' + Va sin(gamma)|^2 + |(u', v', w', p', q', r')|^2``. The result is not an equilibrium
(``v'`` stays about 1.6e-3 m/s^2 at 25 m/s), but it reproduces the published digits
``alpha = 0.050011``, ``delta_e = -0.124778``, ``delta_t = 0.676752``, ``delta_a = 0.001836``,
``delta_r = -0.000303``, provided ``g = 9.8``: the published trim was computed with
``g = 9.8`` (its residual with ``g = 9.81`` points exactly along gravity), while the published
Case-1 check values need ``g = 9.81``, the config default. With ``g = 9.81`` the trim angle of
attack is 0.050107 rad.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, root

from ...errors import ConfigError
from ...state import DA, DE, DR, N_STATES, THETA, U, V, W, Z
from .integrate import airframe_derivatives
from .params import SATURATION

__all__ = ["TrimResult", "trim"]


@dataclass(frozen=True)
class TrimResult:
    """A trimmed operating point.

    Attributes
    ----------
    x : ndarray, shape (12,)
        Trim state (eq. 29 order).
    u : ndarray, shape (3,)
        Trim surfaces ``[delta_A, delta_E, delta_R]`` [rad].
    throttle : float
        Trim throttle.
    alpha, beta, theta : float
        Angle of attack, sideslip and pitch [rad].
    airspeed, altitude, gamma : float
        As requested [m/s, m, rad].
    residual : float
        Largest residual at the solution (``|x'|`` of ``u, v, w, p, q, r``; for
        ``least_squares`` also ``Z' + Va sin(gamma)``).
    method : str
        ``"exact"`` or ``"least_squares"``.
    """

    x: np.ndarray
    u: np.ndarray
    throttle: float
    alpha: float
    beta: float
    theta: float
    airspeed: float
    altitude: float
    gamma: float
    residual: float
    method: str = "exact"


def _state(z, airspeed, altitude, gamma):
    alpha, beta = z[0], z[1]
    x = np.zeros(N_STATES)
    x[U] = airspeed * np.cos(alpha) * np.cos(beta)
    x[V] = airspeed * np.sin(beta)
    x[W] = airspeed * np.sin(alpha) * np.cos(beta)
    x[THETA] = alpha + np.arcsin(np.sin(gamma) / np.cos(beta))
    x[Z] = -altitude
    return x


def _surfaces(z):
    """The deflections ``u = [delta_A, delta_E, delta_R]`` of the unknowns ``z``."""
    u = np.empty(3)
    u[DA], u[DE], u[DR] = z[4], z[2], z[5]
    return u


def _state_ls(z, airspeed, altitude):
    alpha, theta = z[0], z[1]
    x = np.zeros(N_STATES)
    x[U] = airspeed * np.cos(alpha)
    x[W] = airspeed * np.sin(alpha)
    x[THETA] = theta
    x[Z] = -altitude
    return x


def trim(params, airspeed, altitude, gamma=0.0, t=0.0, *, method="exact", key="plant.trim"):
    """Trim the bare airframe (no thrust rule, no inner loop) in steady wings-level flight.

    Parameters
    ----------
    params : ndarray
        Parameter vector.
    airspeed : float
        Airspeed [m/s], > 0.
    altitude : float
        Altitude ``h = -Z`` [m].
    gamma : float
        Flight-path angle [rad], positive climbing.
    t : float
        Time [s] (mass schedule).
    method : {"exact", "least_squares"}
        Exact equilibrium with free sideslip, or the published least-squares formulation with
        ``v = 0`` (module docstring).
    key : str
        Config key named in error messages.

    Returns
    -------
    TrimResult

    Raises
    ------
    ConfigError
        No trim exists, or it needs a throttle outside [0, 1] or a surface beyond the saturation.
    """
    if not airspeed > 0:
        raise ConfigError(f"{key}.airspeed", airspeed, "must be > 0")
    wind = np.zeros(3)
    out = np.empty(N_STATES)

    if method == "exact":

        def residual(z):
            x = _state(z, airspeed, altitude, gamma)
            airframe_derivatives(t, x, _surfaces(z), params, z[3], wind, out)
            return out[:6].copy()

        z0 = np.array([0.05, 0.0, -0.1, 0.6, 0.0, 0.0])
        sol = root(residual, z0, method="hybr", options={"xtol": 1e-14})
        ok = sol.success
        z = sol.x
    elif method == "least_squares":

        def residual(z):
            x = _state_ls(z, airspeed, altitude)
            airframe_derivatives(t, x, _surfaces(z), params, z[3], wind, out)
            return np.concatenate(([out[Z] + airspeed * np.sin(gamma)], out[:6]))

        z0 = np.array([0.05, 0.05 + gamma, -0.1, 0.6, 0.0, 0.0])
        sol = least_squares(residual, z0, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        ok = sol.status > 0
        # report the state in the exact form: beta = 0, theta free
        z = np.array([sol.x[0], 0.0, *sol.x[2:]])
        theta_ls = float(sol.x[1])
    else:
        raise ValueError(f"method must be 'exact' or 'least_squares', got {method!r}")
    res = float(np.max(np.abs(residual(sol.x))))
    if not (ok or res < 1e-10) or not np.all(np.isfinite(sol.x)):
        raise ConfigError(
            f"{key}.airspeed",
            airspeed,
            f"no steady flight found at {altitude} m, gamma={gamma} rad: {sol.message}",
        )
    alpha, beta, de, dt, da, dr = (float(v) for v in z)
    if not 0.0 <= dt <= 1.0:
        raise ConfigError(
            f"{key}.airspeed", airspeed, f"trim needs throttle {dt:.4f}, outside [0, 1]"
        )
    sat = params[SATURATION]
    if max(abs(de), abs(da), abs(dr)) > sat:
        raise ConfigError(
            f"{key}.airspeed",
            airspeed,
            f"trim needs a surface beyond the saturation {sat} rad: "
            f"delta_e={de:.4f}, delta_a={da:.4f}, delta_r={dr:.4f}",
        )
    if method == "exact":
        x = _state(z, airspeed, altitude, gamma)
    else:
        x = _state_ls([alpha, theta_ls], airspeed, altitude)
    u = np.zeros(3)
    u[DA], u[DE], u[DR] = da, de, dr
    return TrimResult(
        x=x,
        u=u,
        throttle=dt,
        alpha=alpha,
        beta=beta,
        theta=float(x[THETA]),
        airspeed=float(airspeed),
        altitude=float(altitude),
        gamma=float(gamma),
        residual=res,
        method=method,
    )
