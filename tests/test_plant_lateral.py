"""The lateral inner loop keeps the vertical-plane experiment in the vertical plane.

The Aerosonde's published data has an unstable spiral mode (about +0.089 1/s at the 25 m/s
trim) and its propeller torque rolls it when delta_A = delta_R = 0. The paper's experiment holds
delta_A = delta_R = 0 and applies turbulence on all three axes.

Gusts here: first-order (Dryden-like) filtered white noise, body axes, standard deviations
(1.0, 1.5, 1.0) m/s and correlation times (8, 8, 4) s, held over each T = 0.5 s sample.
"""

import numpy as np
import pytest
from scipy.signal import lfilter

from msev_cli import state as st
from msev_cli.errors import SimulationFailure
from msev_cli.plant import load

T = 0.5
K = 1200  # 600 s
GUST_STD = (1.0, 1.5, 1.0)
GUST_TAU = (8.0, 8.0, 4.0)
# Documented bounds (docs/aircraft.md) for the loop on, 600 s, the gusts above
Y_BOUND = 10.0  # m
PHI_BOUND = np.radians(5.0)  # rad
LATERAL = [st.V, st.P, st.R, st.PHI, st.PSI]


def gusts(seed):
    rng = np.random.default_rng(seed)
    g = np.empty((K, 3))
    for i in range(3):
        a = np.exp(-T / GUST_TAU[i])
        e = rng.standard_normal(K) * GUST_STD[i] * np.sqrt(1 - a * a)
        g[:, i] = lfilter([1.0], [1.0, -a], e)
    return g


def run(plant, wind, symmetric=False):
    tr = plant.trim()
    x0 = tr.x.copy()
    if symmetric:  # the root finder leaves |beta| ~ 1e-36: make it exactly symmetric
        x0[LATERAL + [st.Y]] = 0.0
    u = np.zeros((K, 3))
    u[:, st.DE] = tr.u[st.DE]  # delta_A = delta_R = 0, as in the paper
    try:
        return plant.simulate(0.0, x0, u, wind, T=T), None
    except SimulationFailure as err:
        return err.trajectory, err


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_loop_on_keeps_wings_level_and_in_plane(seed):
    plant = load("aerosonde")
    wind = gusts(seed)
    assert abs(wind[:, 1].std() - GUST_STD[1]) < 0.5
    traj, failure = run(plant, wind)
    assert failure is None
    assert np.max(np.abs(traj[:, st.Y])) < Y_BOUND
    assert np.max(np.abs(traj[:, st.PHI])) < PHI_BOUND
    # and the commands it adds stay inside the surface bounds
    for k in range(0, K, 50):
        u, _ = plant.applied_inputs(traj[k], [0.0, 0.0, 0.0], wind[min(k, K - 1)])
        assert np.all(np.abs(u) <= plant.saturation)


@pytest.mark.parametrize("seed", [0, 1])
def test_loop_off_spirals_out_of_the_plane(seed):
    plant = load("aerosonde", lateral={"enabled": False})
    traj, failure = run(plant, gusts(seed))
    n = len(traj) if failure is None else failure.step + 1
    traj = traj[:n]
    assert np.max(np.abs(traj[:, st.PHI])) > 3 * PHI_BOUND
    assert np.max(np.abs(traj[:, st.Y])) > 10 * Y_BOUND


def test_loop_off_propeller_torque_alone_rolls_it_off():
    plant = load("aerosonde", lateral={"enabled": False})
    traj, failure = run(plant, np.zeros((K, 3)))
    # within the first minute, wings far from level and off the vertical plane
    first_minute = traj[: int(60 / T) + 1]
    assert np.max(np.abs(first_minute[:, st.PHI])) > 2 * PHI_BOUND
    assert np.max(np.abs(first_minute[:, st.Y])) > Y_BOUND
    # without torque and without gusts it stays in the plane (symmetric flight)
    plant = load("aerosonde", lateral={"enabled": False}, torque=False)
    traj, failure = run(plant, np.zeros((K, 3)), symmetric=True)
    assert failure is None and np.max(np.abs(traj[:, LATERAL + [st.Y]])) < 1e-12


def test_spiral_eigenvalue_and_closed_loop_stability():
    """Bare airframe at the 25 m/s trim: a real eigenvalue near +0.089 1/s (time to double
    ln 2 / 0.089 = 7.8 s). With the loop closed every lateral mode decays, across 23-35 m/s
    and flight-path angles of -0.1..0.1 rad."""
    plant = load("aerosonde")
    tr = plant.trim(25.0, 100.0)
    A, _ = plant.linearize(0.0, tr.x, tr.u, throttle=tr.throttle)
    lam = np.linalg.eigvals(A)
    real_pos = lam[(lam.real > 1e-6)]
    assert real_pos.size == 1 and abs(real_pos[0].imag) == 0.0
    assert abs(real_pos[0].real - 0.089) < 0.001
    for va in (23.0, 25.0, 30.0, 34.0):
        for gamma in (-0.1, 0.0, 0.1):
            if va == 34.0 and gamma > 0:
                continue  # beyond full throttle
            tr = plant.trim(va, 100.0, gamma)
            A, _ = plant.linearize(0.0, tr.x, tr.u * [0, 1, 0], closed_loop=True)
            lam = np.linalg.eigvals(A)
            lam = lam[np.abs(lam) > 1e-6]  # X and Z integrators
            assert np.all(lam.real < -0.05), (va, gamma, lam)
