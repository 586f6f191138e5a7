"""Trim, linearisation, ZOH discretisation and time constants of the aircraft plant.

Published values (Beard & McLain, *Small Unmanned Aircraft*, public companion code, Aerosonde
trimmed in level flight at Va = 25 m/s, altitude 100 m), copied here:

- trim: alpha = 0.05001104395 rad, theta = 0.05001119284 rad, u = 24.968743, w = 1.249755 m/s,
  delta_e = -0.124778, delta_a = 0.001836, delta_r = -0.000303, delta_t = 0.676752;
- longitudinal model, states [u, w, q, theta, h], inputs [delta_e, delta_t], computed by the
  companion code with forward differences of step 0.01 (its ``df_dx``/``df_du``); modes near
  -4.88 +- 9.87j (short period) and -0.104 +- 0.489j rad/s (phugoid).
"""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from msev_cli import state as st
from msev_cli.plant import load
from msev_cli.time_constants import (
    armax_time_constant,
    dominant_time_constant_continuous,
    longitudinal_modes,
)

PUB_TRIM = dict(
    alpha=0.05001104395,
    theta=0.05001119284,
    airspeed=25.000000291,
    delta_e=-0.124778,
    delta_a=0.001836,
    delta_r=-0.000303,
    delta_t=0.676752,
)
PUB_A_LON = np.array(
    [
        [-0.20676658, 0.50039026, -1.21983882, -9.79511927, 0],
        [-0.56064206, -4.46393561, 24.37105023, -0.53938541, 0],
        [0.19993539, -3.99297865, -5.29473836, 0, 0],
        [0, 0, 0.99997406, 0, 0],
        [0.04999035, -0.9987497, 0, 24.99958361, 0],
    ]
)
PUB_B_LON = np.array(
    [[-0.13840016, 8.20722086], [-2.58618345, 0], [-36.11239041, 0], [0, 0], [0, 0]]
)
PUB_SHORT_PERIOD = -4.88 + 9.87j
PUB_PHUGOID = -0.104 + 0.489j

# Mapping of the published longitudinal states [u, w, q, theta, h] to msev's: h = -Z.
LON = [st.U, st.W, st.Q, st.THETA, st.Z]
LON_SIGN = np.diag([1.0, 1.0, 1.0, 1.0, -1.0])


def to_published(A, b_de, b_dt):
    """msev's 12-state A and the delta_e, delta_t columns -> A_lon (5x5), B_lon (5x2)."""
    a_lon = LON_SIGN @ A[np.ix_(LON, LON)] @ LON_SIGN
    b_lon = LON_SIGN @ np.column_stack([b_de[LON], b_dt[LON]])
    return a_lon, b_lon


def published_trim_point():
    x = np.zeros(st.N_STATES)
    va, alpha = PUB_TRIM["airspeed"], PUB_TRIM["alpha"]
    x[st.U] = va * np.cos(alpha)
    x[st.W] = va * np.sin(alpha)
    x[st.THETA] = PUB_TRIM["theta"]
    x[st.Z] = -100.0
    u = np.array([PUB_TRIM["delta_a"], PUB_TRIM["delta_e"], PUB_TRIM["delta_r"]])
    return x, u, PUB_TRIM["delta_t"]


# ---------------------------------------------------------------- trim
def test_trim_reproduces_published_digits():
    """The published trim is the companion code's least-squares trim (v = 0 imposed) computed
    with g = 9.8; with those, every published digit is reproduced."""
    tr = load("aerosonde", g=9.8).trim(25.0, 100.0, method="least_squares")
    assert round(tr.alpha, 6) == 0.050011
    assert round(tr.u[st.DE], 6) == -0.124778
    assert round(tr.throttle, 6) == 0.676752
    assert round(tr.u[st.DA], 6) == 0.001836
    assert round(tr.u[st.DR], 6) == -0.000303
    assert round(tr.x[st.U], 6) == 24.968743
    assert round(tr.x[st.W], 6) == 1.249755


def test_exact_trim_is_an_equilibrium(aerosonde):
    for gamma in (0.0, 0.08, -0.08):
        tr = aerosonde.trim(25.0, 100.0, gamma=gamma)
        xdot = aerosonde.derivatives(0.0, tr.x, tr.u, throttle=tr.throttle)
        np.testing.assert_allclose(xdot[: st.PHI], 0.0, atol=1e-10)
        np.testing.assert_allclose(xdot[[st.PHI, st.THETA, st.PSI]], 0.0, atol=1e-15)
        va = np.linalg.norm(tr.x[[st.U, st.V, st.W]])
        np.testing.assert_allclose(va, 25.0, rtol=1e-14)
        np.testing.assert_allclose(-xdot[st.Z], 25.0 * np.sin(gamma), atol=1e-10)
        assert tr.x[st.PHI] == 0.0 and tr.x[st.Z] == -100.0
    # g = 9.8: the exact equilibrium agrees with the published alpha and delta_e too
    tr = load("aerosonde", g=9.8).trim(25.0, 100.0)
    assert round(tr.alpha, 6) == 0.050011 and round(tr.u[st.DE], 6) == -0.124778


def test_trim_without_torque_is_symmetric():
    tr = load("aerosonde", torque=False).trim(25.0, 100.0)
    assert abs(tr.beta) < 1e-14 and np.all(np.abs(tr.u[[st.DA, st.DR]]) < 1e-14)


def test_trim_out_of_envelope_is_a_clear_error(aerosonde):
    from msev_cli.errors import ConfigError

    with pytest.raises(ConfigError, match="saturation"):
        aerosonde.trim(15.0, 100.0)
    with pytest.raises(ConfigError, match="throttle"):
        aerosonde.trim(35.0, 100.0, gamma=0.1)


# ---------------------------------------------------------------- linearisation
def central_differences(f, z0, h):
    cols = []
    for j in range(z0.size):
        e = np.zeros_like(z0)
        e[j] = h[j]
        cols.append((f(z0 + e) - f(z0 - e)) / (2 * h[j]))
    return np.column_stack(cols)


def test_linearization_matches_central_differences(aerosonde):
    rng = np.random.default_rng(3)
    tr = aerosonde.trim()
    x = tr.x + rng.normal(scale=[0.5, 0.3, 0.3, 0.05, 0.05, 0.05, 0.1, 0.1, 0.05, 5, 5, 5])
    u = tr.u + rng.normal(scale=0.02, size=3)
    wind = np.array([0.7, -0.4, 0.3])
    A, B, b_t = aerosonde.linearize(10.0, x, u, throttle=0.6, wind=wind, return_throttle=True)
    h = 1e-6 * np.maximum(1.0, np.abs(x))
    A_fd = central_differences(lambda z: aerosonde.derivatives(10.0, z, u, 0.6, wind), x, h)
    B_fd = central_differences(
        lambda v: aerosonde.derivatives(10.0, x, v, 0.6, wind), u, [1e-6] * 3
    )
    bt_fd = central_differences(
        lambda v: aerosonde.derivatives(10.0, x, u, v[0], wind), np.array([0.6]), [1e-6]
    )[:, 0]
    scale = np.max(np.abs(A_fd), axis=1, keepdims=True) + 1.0
    np.testing.assert_allclose(A / scale, A_fd / scale, atol=1e-7)
    np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(b_t, bt_fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("rule", ["autothrottle", "fixed"])
def test_closed_loop_linearization_matches_central_differences(rule):
    plant = load("aerosonde", thrust={"rule": rule})
    tr = plant.trim()
    x = tr.x.copy()
    x[[st.V, st.P, st.R, st.PHI, st.PSI, st.Y]] = [0.5, 0.02, -0.03, 0.05, 0.1, 4.0]
    x[st.U] += 0.8
    u = np.array([0.0, tr.u[st.DE], 0.0])
    wind = np.array([0.5, 1.0, -0.2])
    A, B = plant.linearize(0.0, x, u, wind=wind, closed_loop=True)
    h = 1e-6 * np.maximum(1.0, np.abs(x))
    A_fd = central_differences(lambda z: plant.closed_derivatives(0.0, z, u, wind), x, h)
    B_fd = central_differences(lambda v: plant.closed_derivatives(0.0, x, v, wind), u, [1e-6] * 3)
    scale = np.max(np.abs(A_fd), axis=1, keepdims=True) + 1.0
    np.testing.assert_allclose(A / scale, A_fd / scale, atol=1e-7)
    np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)
    # the loops matter: the closed-loop A differs from the bare one
    applied, throttle = plant.applied_inputs(x, u, wind)
    A_bare, _ = plant.linearize(0.0, x, applied, throttle=throttle, wind=wind)
    assert np.max(np.abs(A - A_bare)) > 0.1


def test_published_longitudinal_model(aerosonde):
    """A_lon, B_lon: the companion code's forward differences (step 0.01) of msev's model at the
    published trim reproduce the published matrices to 1e-3 relative, element by element."""
    x, u, dt = published_trim_point()
    f0 = aerosonde.derivatives(0.0, x, u, dt)
    eps = 0.01
    A = np.column_stack(
        [(aerosonde.derivatives(0.0, x + eps * np.eye(12)[j], u, dt) - f0) / eps for j in range(12)]
    )
    b_de = (aerosonde.derivatives(0.0, x, u + eps * np.eye(3)[st.DE], dt) - f0) / eps
    b_dt = (aerosonde.derivatives(0.0, x, u, dt + eps) - f0) / eps
    a_lon, b_lon = to_published(A, b_de, b_dt)
    for ours, pub in ((a_lon, PUB_A_LON), (b_lon, PUB_B_LON)):
        zero = pub == 0
        np.testing.assert_array_less(np.abs(ours[zero]), 1e-12)
        np.testing.assert_allclose(ours[~zero], pub[~zero], rtol=1e-3)


def test_exact_longitudinal_model_has_published_modes(aerosonde):
    """The exact (complex-step) A_lon at the published trim has the published modes, and
    differs from the published A_lon only by the forward-difference error."""
    x, u, dt = published_trim_point()
    A, B, b_t = aerosonde.linearize(0.0, x, u, throttle=dt, return_throttle=True)
    a_lon, _ = to_published(A, B[:, st.DE], b_t)
    lam = np.linalg.eigvals(a_lon)
    lam = lam[np.argsort(-np.abs(lam))]
    sp = lam[0] if lam[0].imag > 0 else lam[1]
    ph = lam[2] if lam[2].imag > 0 else lam[3]
    assert abs(sp - PUB_SHORT_PERIOD) < 0.01
    assert abs(ph - PUB_PHUGOID) < 0.001
    # d(w')/d(theta) = -g sin(theta); the published forward difference adds -g cos(theta) eps/2
    np.testing.assert_allclose(a_lon[1, 3], -9.81 * np.sin(x[st.THETA]), rtol=1e-12)
    np.testing.assert_allclose(
        PUB_A_LON[1, 3] - a_lon[1, 3], -9.81 * np.cos(x[st.THETA]) * 0.01 / 2, rtol=0.02
    )


def test_discretize_is_exact_zoh(aerosonde):
    tr = aerosonde.trim()
    A, B = aerosonde.linearize(0.0, tr.x, tr.u * [0, 1, 0], closed_loop=True)
    Ad, Bd = aerosonde.discretize(A, B, 0.5)
    Ad2, Bd2, *_ = cont2discrete((A, B, np.eye(12), np.zeros((12, 3))), 0.5, method="zoh")
    np.testing.assert_allclose(Ad, Ad2, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Bd, Bd2, rtol=1e-10, atol=1e-12)


def test_discrete_model_predicts_a_small_nonlinear_step(aerosonde):
    """Linearise the closed loop at trim; a 0.005 rad elevator step over one sample moves the
    nonlinear state as Bd predicts, to second order."""
    tr = aerosonde.trim()
    u0 = np.array([0.0, tr.u[st.DE], 0.0])
    x0 = tr.x
    A, B = aerosonde.linearize(0.0, x0, u0, closed_loop=True)
    Ad, Bd = aerosonde.discretize(A, B, 0.5)
    drift = aerosonde.step(0.0, x0, u0, T=0.5) - x0
    du = np.array([0.0, 0.005, 0.0])
    dx_nl = aerosonde.step(0.0, x0, u0 + du, T=0.5) - x0 - drift
    dx_lin = Bd @ du
    np.testing.assert_allclose(dx_nl[[st.W, st.Q, st.THETA, st.Z]],
                               dx_lin[[st.W, st.Q, st.THETA, st.Z]], rtol=0.02)  # fmt: skip


# ---------------------------------------------------------------- time constants
def test_phugoid_time_constant_without_autothrottle():
    plant = load("aerosonde", thrust={"rule": "fixed"}, lateral={"enabled": False})
    x, u, dt = published_trim_point()
    A, B = plant.linearize(0.0, x, u, throttle=dt)
    tau, lam = dominant_time_constant_continuous(A, B, return_eigenvalue=True)
    assert abs(lam - PUB_PHUGOID) < 0.002
    np.testing.assert_allclose(tau, -1.0 / lam.real, rtol=1e-12)
    # the unstable spiral is lateral: it is not excited by delta_E in Z, so it is not dominant
    assert np.max(np.linalg.eigvals(A).real) > 0.08
    assert np.all(longitudinal_modes(A, B).real < 0)


def test_weakly_coupled_spiral_is_not_dominant():
    """At the exact trim the propeller torque leaves a small sideslip, which couples the spiral
    weakly into Z; the residue threshold (1e-3) leaves it out, a threshold of 1e-9 would not."""
    plant = load("aerosonde", thrust={"rule": "fixed"}, lateral={"enabled": False})
    tr = plant.trim()
    assert tr.beta != 0.0
    A, B = plant.linearize(0.0, tr.x, tr.u, throttle=tr.throttle)
    tau = dominant_time_constant_continuous(A, B)
    assert 9.0 < tau < 10.0
    assert dominant_time_constant_continuous(A, B, residue_tol=1e-9) == np.inf


def test_thrust_rule_changes_the_time_constant():
    """The autothrottle feeds airspeed back: the phugoid splits into two real modes and the
    dominant time constant drops from about 9.5 s to about 2.8 s at the 25 m/s trim."""
    taus = {}
    for rule in ("fixed", "autothrottle"):
        plant = load("aerosonde", thrust={"rule": rule})
        tr = plant.trim()
        A, B = plant.linearize(0.0, tr.x, tr.u * [0, 1, 0], closed_loop=True)
        taus[rule], lam = dominant_time_constant_continuous(A, B, return_eigenvalue=True)
        if rule == "autothrottle":
            assert lam.imag == 0.0
    assert 9.0 < taus["fixed"] < 10.0
    assert 2.5 < taus["autothrottle"] < 3.1


def test_armax_time_constant_matches_continuous_definition(aerosonde):
    """Poles z = exp(lambda T) of the discretised longitudinal modes, plus the Z integrator at
    z = 1, give the same dominant time constant from the A polynomial."""
    tr = aerosonde.trim()
    A, B = aerosonde.linearize(0.0, tr.x, tr.u * [0, 1, 0], closed_loop=True)
    T = 0.5
    modes = longitudinal_modes(A, B)
    z = np.concatenate((np.exp(modes * T), [1.0]))
    a = np.real(np.poly(z))[1:]
    np.testing.assert_allclose(
        armax_time_constant(a, T), dominant_time_constant_continuous(A, B), rtol=1e-6
    )


def test_armax_time_constant_edge_cases():
    T = 0.5
    # one pole at 0.9: tau = -T / ln 0.9
    np.testing.assert_allclose(armax_time_constant([-0.9], T), -T / np.log(0.9), rtol=1e-14)
    # dominance by |z|: poles 0.5 and -0.95
    np.testing.assert_allclose(
        armax_time_constant(np.poly([0.5, -0.95])[1:], T), -T / np.log(0.95), rtol=1e-12
    )
    # complex pair of modulus 0.8
    zc = 0.8 * np.exp(1j * 0.6)
    np.testing.assert_allclose(
        armax_time_constant(np.real(np.poly([zc, zc.conjugate()]))[1:], T),
        -T / np.log(0.8),
        rtol=1e-12,
    )
    assert armax_time_constant(np.poly([1.2, 0.5])[1:], T) == np.inf
    assert armax_time_constant(np.poly([-1.0, 0.5])[1:], T) == np.inf
    # only an integrator and a pole at 0: nothing left
    assert np.isnan(armax_time_constant(np.poly([1.0, 0.0])[1:], T))
    assert np.isnan(armax_time_constant([], T))
