"""A plain-numpy implementation of the same aircraft right-hand side, for checks and benchmarks.

It is written independently of the compiled kernels, in the vector form of Stevens & Lewis:
``m (v' + w x v) = F + m g_b`` with ``g_b = R^T [0, 0, g]``,
``J w' = M - w x (J w)`` solved with the full inertia matrix (no c1..c9 coefficients), the
navigation equations through the direction-cosine matrix ``R(phi, theta, psi)``, and the Euler
rates through ``H(phi, theta)``. The airframe forces follow the same published reference model as
:mod:`msev_cli.plant.aerosonde`. It reads the same parameter vector.

Use it to cross-check the compiled model (tests) and as the plain-numpy baseline of
``bench/bench_plant.py``; one evaluation costs a few hundred times the compiled one.
"""

import numpy as np

from .params import (
    AIRSPEED_REF,
    AR,
    ATMOSPHERE,
    CD_DE,
    CD_P,
    CD_Q,
    CELL_0,
    CELL_BETA,
    CELL_DA,
    CELL_DR,
    CELL_P,
    CELL_R,
    CL_0,
    CL_ALPHA,
    CL_DE,
    CL_Q,
    CM_0,
    CM_ALPHA,
    CM_DE,
    CM_Q,
    CN_0,
    CN_BETA,
    CN_DA,
    CN_DR,
    CN_P,
    CN_R,
    CQ_0,
    CQ_1,
    CQ_2,
    CT_0,
    CT_1,
    CT_2,
    CY_0,
    CY_BETA,
    CY_DA,
    CY_DR,
    CY_P,
    CY_R,
    D_PROP,
    E_OSWALD,
    H_REF,
    I_0,
    JX,
    JXZ,
    JY,
    JZ,
    K_AIRSPEED,
    K_P,
    K_PHI,
    K_Q,
    K_R,
    K_V,
    K_Y,
    K_YDOT,
    LAT_ON,
    MASS,
    MASS_MIN,
    MASS_RATE,
    PHI_CMD_MAX,
    R_MOTOR,
    RHO,
    SATURATION,
    STALL_ALPHA0,
    STALL_M,
    THROTTLE_MAX,
    THROTTLE_MIN,
    THROTTLE_REF,
    THRUST_RULE,
    TORQUE_ON,
    V_MAX,
    B,
    C,
    G,
    S,
)
from .state import DA, DE, DR, PHI, PSI, THETA, P, R, U, W, Y


def _cross(a, b):
    """``a x b`` for 3-vectors (``np.cross`` costs more than the whole airframe)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _rotation(phi, theta, psi):
    """Body-to-NED direction-cosine matrix of the 3-2-1 Euler angles."""
    cph, sph = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cps, sps = np.cos(psi), np.sin(psi)
    rz = np.array([[cps, -sps, 0.0], [sps, cps, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cth, 0.0, sth], [0.0, 1.0, 0.0], [-sth, 0.0, cth]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cph, -sph], [0.0, sph, cph]])
    return rz @ ry @ rx


def airframe_forces(p, x, delta, throttle, wind):
    """Body force (3,) without gravity and moment (3,) of the published Aerosonde model."""
    vel_r = x[U : W + 1] - wind
    va = np.linalg.norm(vel_r)
    alpha = np.arctan2(vel_r[2], vel_r[0])
    beta = np.arcsin(vel_r[1] / va)
    rho = p[RHO]
    if p[ATMOSPHERE] == 1:
        t_ref = 288.15 - 0.0065 * p[H_REF]
        rho = rho * ((288.15 + 0.0065 * x[11]) / t_ref) ** (9.80665 / (287.05287 * 0.0065) - 1)
    qbar = 0.5 * rho * va**2
    rates = x[P : R + 1]
    pn, qn, rn = rates * np.array([p[B], p[C], p[B]]) / (2 * va)
    m_, a0 = p[STALL_M], p[STALL_ALPHA0]
    sigma = (1 + np.exp(-m_ * (alpha - a0)) + np.exp(m_ * (alpha + a0))) / (
        (1 + np.exp(-m_ * (alpha - a0))) * (1 + np.exp(m_ * (alpha + a0)))
    )
    cl_lin = p[CL_0] + p[CL_ALPHA] * alpha
    cl = (1 - sigma) * cl_lin + sigma * 2 * np.sign(alpha) * np.sin(alpha) ** 2 * np.cos(alpha)
    cd = p[CD_P] + cl_lin**2 / (np.pi * p[E_OSWALD] * p[AR])
    da, de, dr = delta[DA], delta[DE], delta[DR]
    lift = qbar * p[S] * (cl + p[CL_Q] * qn + p[CL_DE] * de)
    drag = qbar * p[S] * (cd + p[CD_Q] * qn + p[CD_DE] * de)
    lat = np.array([1.0, beta, pn, rn, da, dr])
    cy = np.dot([p[i] for i in (CY_0, CY_BETA, CY_P, CY_R, CY_DA, CY_DR)], lat)
    cell = np.dot(
        [p[i] for i in (CELL_0, CELL_BETA, CELL_P, CELL_R, CELL_DA, CELL_DR)],
        lat,
    )
    cn = np.dot([p[i] for i in (CN_0, CN_BETA, CN_P, CN_R, CN_DA, CN_DR)], lat)
    cm = p[CM_0] + p[CM_ALPHA] * alpha + p[CM_Q] * qn + p[CM_DE] * de

    # propeller: positive root of the motor-torque balance
    d = p[D_PROP]
    coef_a = rho * d**5 * p[CQ_0] / (2 * np.pi) ** 2
    coef_b = rho * d**4 * p[CQ_1] * va / (2 * np.pi) + p[K_Q] * p[K_V] / p[R_MOTOR]
    coef_c = (
        rho * d**3 * p[CQ_2] * va**2 - p[K_Q] * p[V_MAX] * throttle / p[R_MOTOR] + p[K_Q] * p[I_0]
    )
    omega = (-coef_b + np.sqrt(coef_b**2 - 4 * coef_a * coef_c)) / (2 * coef_a)
    n_rev = np.array([omega**2 / (2 * np.pi) ** 2, va * omega / (2 * np.pi), va**2])
    thrust = np.dot(rho * d ** np.array([4, 3, 2]) * [p[CT_0], p[CT_1], p[CT_2]], n_rev)
    torque = np.dot(rho * d ** np.array([5, 4, 3]) * [p[CQ_0], p[CQ_1], p[CQ_2]], n_rev)

    ca, sa = np.cos(alpha), np.sin(alpha)
    force = np.array([-drag * ca + lift * sa + thrust, qbar * p[S] * cy, -drag * sa - lift * ca])
    moment = qbar * p[S] * np.array([p[B] * cell, p[C] * cm, p[B] * cn])
    moment[0] -= p[TORQUE_ON] * torque
    return force, moment


def airframe_derivatives(p, x, delta, throttle, wind, t=0.0):
    """``x' = f(x, u)`` of the bare airframe; same contract as the compiled version."""
    m0 = p[MASS]
    mass = max(m0 + p[MASS_RATE] * t, p[MASS_MIN])
    jx, jy, jz, jxz = (mass / m0) * p[[JX, JY, JZ, JXZ]]
    inertia = np.array([[jx, 0.0, -jxz], [0.0, jy, 0.0], [-jxz, 0.0, jz]])
    force, moment = airframe_forces(p, x, delta, throttle, wind)
    phi, psi, theta = x[PHI], x[PSI], x[THETA]
    rot = _rotation(phi, theta, psi)
    vel = x[U : W + 1]
    omega = x[P : R + 1]
    g_body = rot.T @ np.array([0.0, 0.0, p[G]])
    vel_dot = force / mass + g_body - _cross(omega, vel)
    omega_dot = np.linalg.solve(inertia, moment - _cross(omega, inertia @ omega))
    sph, cph, tth, cth = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
    h = np.array([[1.0, sph * tth, cph * tth], [0.0, cph, -sph], [0.0, sph / cth, cph / cth]])
    phi_dot, theta_dot, psi_dot = h @ omega
    out = np.empty(12)
    out[U : W + 1] = vel_dot
    out[P : R + 1] = omega_dot
    out[PHI], out[PSI], out[THETA] = phi_dot, psi_dot, theta_dot
    out[9:12] = rot @ vel
    return out


def closed_derivatives(p, x, u_cmd, wind, t=0.0):
    """``x' = f(x, u_cmd)`` with the thrust rule, the lateral loop and the saturation closed."""
    sat = p[SATURATION]
    delta = np.array(u_cmd, dtype=float)
    if p[LAT_ON]:
        y_dot = (_rotation(x[PHI], x[THETA], x[PSI]) @ x[U : W + 1])[1]
        phi_max = p[PHI_CMD_MAX]
        phi_cmd = min(max(-p[K_Y] * x[Y] - p[K_YDOT] * y_dot, -phi_max), phi_max)
        delta[DA] += p[K_PHI] * (phi_cmd - x[PHI]) - p[K_P] * x[P]
        delta[DR] += p[K_R] * x[R]
    delta = np.clip(delta, -sat, sat)
    throttle = p[THROTTLE_REF]
    if p[THRUST_RULE] == 1:
        throttle += p[K_AIRSPEED] * (p[AIRSPEED_REF] - np.linalg.norm(x[U : W + 1] - wind))
    throttle = min(max(throttle, p[THROTTLE_MIN]), p[THROTTLE_MAX])
    return airframe_derivatives(p, x, delta, throttle, wind, t)
