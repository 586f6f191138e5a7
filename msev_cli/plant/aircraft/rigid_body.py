"""Flat-Earth rigid-body equations of motion, eqs. (14)-(25) as corrected in ERRATA.

Nothing here depends on the airframe: the body forces and moments come in as arguments
(:mod:`msev_cli.plant.aircraft.aerosonde` computes them for the Aerosonde). References: Stevens & Lewis,
*Aircraft Control and Simulation*, 2nd ed., sec. 1.7; Beard & McLain, *Small Unmanned Aircraft*,
eqs. (3.14)-(3.17) and (3.13) for the inertia coefficients.

The functions are generic in the scalar type (float or complex) so that the complex-step
linearisation in :mod:`msev_cli.plant.aircraft.linearize` can call them.
"""

import numpy as np

from ...state import PHI, PSI, THETA, P, Q, R, U, V, W, X, Y, Z
from .jit import plant_kernel

__all__ = ["ground_velocity", "inertia_coefficients", "navigation", "rigid_body_derivatives"]


@plant_kernel
def inertia_coefficients(jx, jy, jz, jxz):
    """Coefficients c1..c9 of the moment equations with full inertia coupling (ERRATA).

    With ``Gamma = Jx Jz - Jxz^2``: ``c1 = ((Jy - Jz) Jz - Jxz^2) / Gamma``,
    ``c2 = (Jx - Jy + Jz) Jxz / Gamma``, ``c3 = Jz / Gamma``, ``c4 = Jxz / Gamma``,
    ``c5 = (Jz - Jx) / Jy``, ``c6 = Jxz / Jy``, ``c7 = 1 / Jy``,
    ``c8 = (Jx (Jx - Jy) + Jxz^2) / Gamma``, ``c9 = Jx / Gamma``.

    Returns
    -------
    tuple of 9 floats
    """
    gam = jx * jz - jxz * jxz
    c1 = ((jy - jz) * jz - jxz * jxz) / gam
    c2 = (jx - jy + jz) * jxz / gam
    c3 = jz / gam
    c4 = jxz / gam
    c5 = (jz - jx) / jy
    c6 = jxz / jy
    c7 = 1.0 / jy
    c8 = (jx * (jx - jy) + jxz * jxz) / gam
    c9 = jx / gam
    return c1, c2, c3, c4, c5, c6, c7, c8, c9


@plant_kernel
def navigation(u, v, w, cph, sph, cth, sth, cps, sps):
    """Eqs. (23)-(25), as corrected in ERRATA: the ground velocity (dX/dt, dY/dt, dZ/dt) in NED.

    The body velocity ``[u, v, w]`` rotated to Earth axes with the 3-2-1 Euler angles, given as
    their cosines and sines (``cph = cos(phi)``, ...):
    ``X' = u cθcψ + v(sφsθcψ − cφsψ) + w(cφsθcψ + sφsψ)``,
    ``Y' = u cθsψ + v(sφsθsψ + cφcψ) + w(cφsθsψ − sφcψ)``,
    ``Z' = −u sθ + v sφcθ + w cφcθ`` (Z down).

    Returns
    -------
    tuple of 3 floats
    """
    xdot = u * cth * cps + v * (sph * sth * cps - cph * sps) + w * (cph * sth * cps + sph * sps)
    ydot = u * cth * sps + v * (sph * sth * sps + cph * cps) + w * (cph * sth * sps - sph * cps)
    zdot = -u * sth + v * sph * cth + w * cph * cth
    return xdot, ydot, zdot


@plant_kernel
def ground_velocity(x):
    """:func:`navigation` at the state ``x``: (dX/dt, dY/dt, dZ/dt) [m/s]."""
    return navigation(
        x[U], x[V], x[W],
        np.cos(x[PHI]), np.sin(x[PHI]), np.cos(x[THETA]), np.sin(x[THETA]),
        np.cos(x[PSI]), np.sin(x[PSI]),
    )  # fmt: skip


@plant_kernel
def rigid_body_derivatives(x, fx, fy, fz, l, m, n, mass, jx, jy, jz, jxz, g, out):
    """Eqs. (14)-(25), as corrected in ERRATA: state derivative of the flat-Earth rigid body.

    - Forces (14)-(16): ``u' = r v - q w - g sin(theta) + Fx/m``,
      ``v' = p w - r u + g cos(theta) sin(phi) + Fy/m``,
      ``w' = q u - p v + g cos(theta) cos(phi) + Fz/m``.
    - Moments (17)-(19) with full inertia coupling:
      ``p' = (c1 r + c2 p) q + c3 L + c4 N``, ``q' = c5 p r - c6 (p^2 - r^2) + c7 M``,
      ``r' = (c8 p - c2 r) q + c4 L + c9 N``.
    - Euler kinematics (20)-(22) as printed; navigation (23)-(25) in NED, ``Z`` down.

    Parameters
    ----------
    x : ndarray, shape (12,)
        State ``[u, v, w, p, q, r, phi, psi, theta, X, Y, Z]``, eq. (29).
    fx, fy, fz : float
        Body-axis forces other than gravity [N].
    l, m, n : float
        Body-axis roll, pitch and yaw moments [N m].
    mass : float
        Mass [kg].
    jx, jy, jz, jxz : float
        Inertias [kg m^2]; the inertia matrix is ``[[Jx, 0, -Jxz], [0, Jy, 0], [-Jxz, 0, Jz]]``.
    g : float
        Gravitational acceleration [m/s^2].
    out : ndarray, shape (12,)
        Filled with the derivative and returned.

    Returns
    -------
    out : ndarray, shape (12,)
    """
    u = x[U]
    v = x[V]
    w = x[W]
    p = x[P]
    q = x[Q]
    r = x[R]
    cph = np.cos(x[PHI])
    sph = np.sin(x[PHI])
    cth = np.cos(x[THETA])
    sth = np.sin(x[THETA])
    cps = np.cos(x[PSI])
    sps = np.sin(x[PSI])

    out[U] = r * v - q * w - g * sth + fx / mass
    out[V] = p * w - r * u + g * cth * sph + fy / mass
    out[W] = q * u - p * v + g * cth * cph + fz / mass

    c1, c2, c3, c4, c5, c6, c7, c8, c9 = inertia_coefficients(jx, jy, jz, jxz)
    out[P] = (c1 * r + c2 * p) * q + c3 * l + c4 * n
    out[Q] = c5 * p * r - c6 * (p * p - r * r) + c7 * m
    out[R] = (c8 * p - c2 * r) * q + c4 * l + c9 * n

    qs_rc = q * sph + r * cph
    out[PHI] = p + qs_rc * sth / cth
    out[PSI] = qs_rc / cth
    out[THETA] = q * cph - r * sph

    out[X], out[Y], out[Z] = navigation(u, v, w, cph, sph, cth, sth, cps, sps)
    return out


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
