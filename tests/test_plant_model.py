"""The aircraft model against independent references.

Reference values, copied here so that tests need nothing outside the repository:

- "Case 1": Beard & McLain, *Small Unmanned Aircraft: Theory and Practice*, check values of the
  book's public companion code (Aerosonde forces, moments and derivatives at one state).
- Tumbling brick: NASA/TM-2015-218675 (NESC 6-DOF check cases), check case 02, "tumbling brick,
  no damping": torque-free rigid body with principal inertias.
"""

import numpy as np
from numba import njit

from msev_cli import state as st
from msev_cli.plant import load
from msev_cli.plant.aircraft import numpy_model
from msev_cli.plant.aircraft.rigid_body import rigid_body_derivatives

# ---------------------------------------------------------------- Case 1 (Beard & McLain)
CASE1_STATE = dict(Z=-100.0, u=25.0)  # north 0, east 0, down -100 m, level, zero rates
CASE1_INPUT = dict(delta_e=-0.2, delta_a=0.0, delta_r=0.005, delta_t=0.5)
CASE1_THRUST = -12.43072534597213
CASE1_TORQUE = -0.49879620097737787
CASE1_FORCE = [-12.109717001006562, 0.20707328125, 63.44373750624077]
CASE1_MOMENT = [0.5063701133123779, 8.75643373378125, -0.21774997963125006]
CASE1_DERIV = {
    st.U: -1.1008833637278692,
    st.V: 0.01882484375,
    st.W: 5.767612500567343,
    st.P: 0.6021690003674433,
    st.Q: 7.714919589234582,
    st.R: -0.08257466286924951,
}

# ---------------------------------------------------------------- NASA check case 02
SLUG_FT2 = 1.3558179483314004  # kg m^2 per slug ft^2
BRICK_INERTIA = np.array([0.001894220, 0.006211019, 0.007194665]) * SLUG_FT2
BRICK_RATES0_DEG = (10.0, 20.0, 30.0)
BRICK_RATES_DEG = {
    1.0: (4.2588419, 23.1199429, 28.3798178),
    2.0: (-1.7508153, 23.6495578, 28.0713200),
    4.0: (-12.9910510, 16.9407268, 31.2962582),
}


def case1():
    x = np.zeros(st.N_STATES)
    x[st.U] = CASE1_STATE["u"]
    x[st.Z] = CASE1_STATE["Z"]
    u = np.zeros(st.N_INPUTS)
    u[st.DA], u[st.DE], u[st.DR] = (CASE1_INPUT[k] for k in ("delta_a", "delta_e", "delta_r"))
    return x, u, CASE1_INPUT["delta_t"]


def test_state_constants():
    assert (st.U, st.V, st.W, st.P, st.Q, st.R) == tuple(range(6))
    assert (st.PHI, st.PSI, st.THETA, st.X, st.Y, st.Z) == tuple(range(6, 12))
    assert st.STATE_NAMES[st.PSI] == "psi" and st.STATE_NAMES[st.THETA] == "theta"
    assert len(st.STATE_NAMES) == len(st.STATE_UNITS) == st.N_STATES
    assert st.INPUT_NAMES == ("delta_A", "delta_E", "delta_R")


def test_case1_forces_and_moments(aerosonde):
    x, u, dt = case1()
    fm = aerosonde.forces_moments(0.0, x, u, throttle=dt)
    np.testing.assert_allclose(fm.thrust, CASE1_THRUST, rtol=1e-6)
    np.testing.assert_allclose(fm.torque, CASE1_TORQUE, rtol=1e-6)
    np.testing.assert_allclose(fm.force, CASE1_FORCE, rtol=1e-6)
    np.testing.assert_allclose(fm.moment, CASE1_MOMENT, rtol=1e-6)


def test_case1_derivatives(aerosonde):
    x, u, dt = case1()
    xdot = aerosonde.derivatives(0.0, x, u, throttle=dt)
    for index, ref in CASE1_DERIV.items():
        np.testing.assert_allclose(xdot[index], ref, rtol=1e-6, err_msg=st.STATE_NAMES[index])
    # kinematics of level flight along X at 25 m/s
    np.testing.assert_allclose(xdot[[st.PHI, st.PSI, st.THETA]], 0.0, atol=1e-15)
    np.testing.assert_allclose(xdot[[st.X, st.Y, st.Z]], [25.0, 0.0, 0.0], atol=1e-12)


def test_case1_without_torque_changes_roll_only(aerosonde):
    x, u, dt = case1()
    off = load("aerosonde", torque=False)
    fm_on = aerosonde.forces_moments(0.0, x, u, throttle=dt)
    fm_off = off.forces_moments(0.0, x, u, throttle=dt)
    np.testing.assert_allclose(fm_on.moment[0] - fm_off.moment[0], -CASE1_TORQUE, rtol=1e-12)
    np.testing.assert_array_equal(fm_on.force, fm_off.force)
    np.testing.assert_array_equal(fm_on.moment[1:], fm_off.moment[1:])


@njit(cache=False)
def _torque_free_rk4(x, jx, jy, jz, h, n):
    out = np.empty(12)
    k = np.empty((4, 12))
    for _ in range(n):
        rigid_body_derivatives(x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, jx, jy, jz, 0.0, 0.0, out)
        k[0] = out
        rigid_body_derivatives(x + 0.5 * h * k[0], 0, 0, 0, 0, 0, 0, 1.0, jx, jy, jz, 0.0, 0.0, out)
        k[1] = out
        rigid_body_derivatives(x + 0.5 * h * k[1], 0, 0, 0, 0, 0, 0, 1.0, jx, jy, jz, 0.0, 0.0, out)
        k[2] = out
        rigid_body_derivatives(x + h * k[2], 0, 0, 0, 0, 0, 0, 1.0, jx, jy, jz, 0.0, 0.0, out)
        k[3] = out
        x = x + h / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
    return x


def test_tumbling_brick_body_rates():
    """NASA check case 02: Euler's torque-free equations with principal inertias."""
    x = np.zeros(st.N_STATES)
    x[[st.P, st.Q, st.R]] = np.radians(BRICK_RATES0_DEG)
    jx, jy, jz = BRICK_INERTIA
    h = 1e-3
    t = 0.0
    for t_ref in sorted(BRICK_RATES_DEG):
        n = round((t_ref - t) / h)
        x = _torque_free_rk4(x, jx, jy, jz, h, n)
        t = t_ref
        rates = np.degrees(x[[st.P, st.Q, st.R]])
        np.testing.assert_allclose(rates, BRICK_RATES_DEG[t_ref], rtol=0, atol=1e-6)


def test_rigid_body_gravity_and_kinematics():
    """At rest in a 30 deg bank and 10 deg pitch, only gravity acts: g in body axes."""
    x = np.zeros(st.N_STATES)
    x[st.PHI], x[st.THETA], x[st.PSI] = np.radians([30.0, 10.0, 45.0])
    out = np.empty(st.N_STATES)
    g = 9.81
    rigid_body_derivatives(x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0, 1.0, 1.0, 0.0, g, out)
    phi, theta = x[st.PHI], x[st.THETA]
    expected = g * np.array(
        [-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)]
    )
    np.testing.assert_allclose(out[[st.U, st.V, st.W]], expected, rtol=1e-14)
    np.testing.assert_array_equal(out[3:], 0.0)


def test_compiled_model_equals_independent_numpy_form(aerosonde):
    """c1..c9 scalar form (ERRATA) against J w' = M - w x Jw with the full inertia matrix and
    the direction-cosine matrix, at a state with every term non-zero."""
    rng = np.random.default_rng(7)
    p_mass = load("aerosonde", mass_rate=-0.01)
    for model in (aerosonde, p_mass):
        for _ in range(5):
            x = np.array([24.0, 1.0, 2.0, 0.3, -0.2, 0.1, 0.4, 0.7, 0.2, 10.0, -5.0, -120.0])
            x += rng.normal(scale=0.05, size=12)
            u = rng.uniform(-0.2, 0.2, size=3)
            wind = rng.normal(scale=1.0, size=3)
            t = rng.uniform(0, 300)
            a = model.closed_derivatives(t, x, u, wind=wind)
            b = numpy_model.closed_derivatives(t, x, u, model.params, wind)
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-12)
            a = model.derivatives(t, x, u, throttle=0.4, wind=wind)
            b = numpy_model.airframe_derivatives(t, x, u, model.params, 0.4, wind)
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-12)


def test_wind_enters_through_relative_velocity(aerosonde):
    """A body-axis air-mass velocity equal to the body velocity means zero airspeed change
    when both shift together: f(x + d, wind + d) has the same forces as f(x, wind)."""
    x, u, dt = case1()
    d = np.array([1.5, -0.7, 0.4])
    fm0 = aerosonde.forces_moments(0.0, x, u, throttle=dt, gravity=False)
    x2 = x.copy()
    x2[[st.U, st.V, st.W]] += d
    fm1 = aerosonde.forces_moments(0.0, x2, u, throttle=dt, wind=d, gravity=False)
    np.testing.assert_allclose(fm1.force, fm0.force, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(fm1.moment, fm0.moment, rtol=1e-13, atol=1e-13)
    # and a head wind (air mass moving towards -x) raises the airspeed: more lift, so a more
    # negative fz (z is down), at the same ground speed
    fm2 = aerosonde.forces_moments(0.0, x, u, throttle=dt, wind=[-3.0, 0.0, 0.0], gravity=False)
    assert fm2.force[2] < fm0.force[2]


def test_mass_schedule():
    """m(t) = m0 + mass_rate t, floored at mass_min; inertias scale with m(t)/m0."""
    base = load("aerosonde")
    burn = load("aerosonde", mass_rate=-0.01, mass_min=9.0)
    x, u, dt = case1()
    x[[st.P, st.Q, st.R]] = [0.1, 0.2, -0.1]
    np.testing.assert_array_equal(burn.derivatives(0.0, x, u, dt), base.derivatives(0.0, x, u, dt))
    m1 = 11.0 - 0.01 * 100.0
    scaled = load(
        "aerosonde",
        mass=m1,
        mass_min=5.0,
        inertia={k: v * m1 / 11.0 for k, v in base.config["inertia"].items()},
    )
    np.testing.assert_allclose(
        burn.derivatives(100.0, x, u, dt), scaled.derivatives(0.0, x, u, dt), rtol=1e-13
    )
    floor = load("aerosonde", mass=9.0, mass_min=5.0, inertia={
        k: v * 9.0 / 11.0 for k, v in base.config["inertia"].items()
    })  # fmt: skip
    np.testing.assert_allclose(
        burn.derivatives(1000.0, x, u, dt), floor.derivatives(0.0, x, u, dt), rtol=1e-13
    )


def test_symmetric_flight_stays_symmetric():
    """No propeller torque, delta_A = delta_R = 0, wings level: v, p, r, phi, psi and Y stay 0
    over 100 s of elevator doublets, with the lateral loop off and on."""
    for lateral in (False, True):
        plant = load("aerosonde", torque=False, lateral={"enabled": lateral})
        tr = plant.trim()
        assert tr.beta == 0.0 or abs(tr.beta) < 1e-15
        x0 = tr.x.copy()
        x0[[st.V, st.P, st.R, st.PHI, st.PSI, st.Y]] = 0.0
        k = 200
        u = np.zeros((k, 3))
        t = np.arange(k) * 0.5
        u[:, st.DE] = tr.u[st.DE] + 0.03 * np.sign(np.sin(2 * np.pi * t / 20.0))
        wind = np.zeros((k, 3))
        wind[:, 0] = 1.5 * np.sin(0.3 * t)  # longitudinal gusts keep it symmetric
        wind[:, 2] = 1.0 * np.cos(0.2 * t)
        traj = plant.simulate(0.0, x0, u, wind, T=0.5)
        lateral_states = traj[:, [st.V, st.P, st.R, st.PHI, st.PSI, st.Y]]
        assert np.max(np.abs(lateral_states)) <= 1e-12
        assert np.ptp(traj[:, st.Z]) > 1.0  # the longitudinal motion is not trivial
