"""Linearisation of the 12th-order model and its exact zero-order-hold discretisation.

The Jacobians take the arguments of the right-hand sides they differentiate, in the plant's
calling convention ``(t, x, u, params, ...)`` (:mod:`msev_cli.plant.aircraft.integrate`):
:func:`airframe_jacobians` ``(t, x, u, params, throttle, wind)`` and
:func:`closed_loop_jacobians` ``(t, x, u_cmd, params, wind)``.

:func:`airframe_jacobians` differentiates the bare airframe ``f(t, x, u, throttle)`` by the
complex-step method (Squire & Trapp, SIAM Review 40, 1998; Martins, Sturdza & Alonso, ACM TOMS
29, 2003): ``df/dx_j = Im f(x + i h e_j) / h``. It has no subtractive cancellation, so with
``h = 1e-30`` the Jacobian is exact to round-off, and it is independent of the central finite
differences that the tests compare it with.

:func:`closed_loop_jacobians` adds the thrust rule and the lateral inner loop by the chain rule:
both are explicit functions of the state, so their Jacobians are exact too.
"""

import numpy as np

from ...state import DA, DE, DR, N_INPUTS, N_STATES, PHI, P, R, U, V, W, Y
from ..flight import discretize  # the zero-order hold both aircraft kinds share
from .integrate import airframe_derivatives, applied_inputs, ground_track_rate, lateral_loop
from .jit import plant_kernel
from .params import (
    AIRSPEED_REF,
    K_AIRSPEED,
    K_P,
    K_PHI,
    K_R,
    K_Y,
    K_YDOT,
    LAT_ON,
    PHI_CMD_MAX,
    SATURATION,
    THROTTLE_MAX,
    THROTTLE_MIN,
    THROTTLE_REF,
    THRUST_RULE,
    THRUST_RULES,
)

__all__ = ["airframe_jacobians", "closed_loop_jacobians", "discretize"]

_H = 1e-30


@plant_kernel
def _complex_step(t, x, u4, params, wind, h, jac):
    """Fill ``jac`` (12 x 16) with df/d[x, delta_a, delta_e, delta_r, delta_t], where
    ``u4 = [delta_a, delta_e, delta_r, delta_t]``."""
    xc = np.empty(N_STATES, dtype=np.complex128)
    out = np.empty(N_STATES, dtype=np.complex128)
    uc = np.empty(4, dtype=np.complex128)
    for j in range(N_STATES + 4):
        for i in range(N_STATES):
            xc[i] = x[i]
        for i in range(4):
            uc[i] = u4[i]
        if j < N_STATES:
            xc[j] += 1j * h
        else:
            uc[j - N_STATES] += 1j * h
        airframe_derivatives(t, xc, uc[:3], params, uc[3], wind, out)
        for i in range(N_STATES):
            jac[i, j] = out[i].imag / h
    return jac


def airframe_jacobians(t, x, u, params, throttle, wind=None):
    """Jacobians of the bare airframe, eq. (28), at ``(t, x, u, throttle)``, by complex step.

    Parameters
    ----------
    t : float
        Time [s] (mass schedule).
    x : array_like, shape (12,)
        State.
    u : array_like, shape (3,)
        Applied ``[delta_A, delta_E, delta_R]`` [rad].
    params : ndarray
        Parameter vector.
    throttle : float
        Throttle.
    wind : array_like, shape (3,), optional
        Body-axis air-mass velocity [m/s]; zero by default.

    Returns
    -------
    A : ndarray, shape (12, 12)
        ``df/dx``.
    B : ndarray, shape (12, 3)
        ``df/du``.
    b_throttle : ndarray, shape (12,)
        ``df/d(throttle)``.
    """
    x = np.asarray(x, dtype=float)
    u4 = np.array([u[DA], u[DE], u[DR], throttle], dtype=float)
    wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
    jac = np.empty((N_STATES, N_STATES + 4))
    _complex_step(float(t), x, u4, params, wind, _H, jac)
    return jac[:, :N_STATES].copy(), jac[:, N_STATES : N_STATES + 3].copy(), jac[:, -1].copy()


def _unclipped(value, lo, hi):
    return 1.0 if lo < value < hi else 0.0


def closed_loop_jacobians(t, x, u_cmd, params, wind=None):
    """Jacobians of ``x' = f(t, x, u_cmd)`` with the thrust rule and the lateral loop closed.

    The applied inputs are ``delta = sat(u_cmd + K_lat(x))`` and
    ``delta_t = clip(throttle_ref + k (airspeed_ref - Va(x)))``
    (:func:`msev_cli.plant.aircraft.integrate.applied_inputs`). With the bare Jacobians ``A``, ``B``,
    ``b_t``: ``A_cl = A + B S dK_lat/dx + b_t s_t d(delta_t)/dx`` and ``B_cl = B S``, where ``S``
    and ``s_t`` are 1 on the unsaturated channels and 0 on the saturated ones (the derivative of
    the clip, taken as 0 on its boundary).

    Parameters
    ----------
    t : float
        Time [s] (mass schedule).
    x : array_like, shape (12,)
        State.
    u_cmd : array_like, shape (3,)
        Commanded ``[delta_A, delta_E, delta_R]`` [rad].
    params : ndarray
        Parameter vector.
    wind : array_like, shape (3,), optional
        Body-axis air-mass velocity [m/s]; zero by default.

    Returns
    -------
    A_cl : ndarray, shape (12, 12)
    B_cl : ndarray, shape (12, 3)
    """
    x = np.asarray(x, dtype=float)
    u_cmd = np.asarray(u_cmd, dtype=float)
    wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
    da, de, dr, dt = applied_inputs(x, u_cmd, params, wind)
    A, B, b_t = airframe_jacobians(t, x, [da, de, dr], params, dt, wind)
    sat = params[SATURATION]

    dlat = np.zeros((N_INPUTS, N_STATES))
    if params[LAT_ON] != 0.0:
        phi_max = params[PHI_CMD_MAX]
        phi_cmd_raw = -params[K_Y] * x[Y] - params[K_YDOT] * ground_track_rate(x)
        dphi_cmd = np.zeros(N_STATES)
        if -phi_max < phi_cmd_raw < phi_max:
            dphi_cmd[Y] = -params[K_Y]
            dphi_cmd -= params[K_YDOT] * A[Y]  # d(dY/dt)/dx is the Y row of A: kinematics
        dlat[DA] = params[K_PHI] * dphi_cmd
        dlat[DA, PHI] -= params[K_PHI]
        dlat[DA, P] -= params[K_P]
        dlat[DR, R] = params[K_R]
    lat_a, lat_r = lateral_loop(x, params)
    s = np.diag(
        [
            _unclipped(u_cmd[DA] + lat_a, -sat, sat),
            _unclipped(u_cmd[DE], -sat, sat),
            _unclipped(u_cmd[DR] + lat_r, -sat, sat),
        ]
    )
    A_cl = A + B @ s @ dlat
    B_cl = B @ s

    if params[THRUST_RULE] == THRUST_RULES["autothrottle"]:
        raw = params[THROTTLE_REF]
        ur, vr, wr = x[U] - wind[0], x[V] - wind[1], x[W] - wind[2]
        va = np.sqrt(ur * ur + vr * vr + wr * wr)
        raw += params[K_AIRSPEED] * (params[AIRSPEED_REF] - va)
        if params[THROTTLE_MIN] < raw < params[THROTTLE_MAX]:
            dthr = np.zeros(N_STATES)
            dthr[[U, V, W]] = -params[K_AIRSPEED] * np.array([ur, vr, wr]) / va
            A_cl = A_cl + np.outer(b_t, dthr)
    return A_cl, B_cl


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
