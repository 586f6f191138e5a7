"""Named indices of the aircraft state and input vectors.

The state order is the paper's eq. (29) and the input order its eq. (30)::

    x = [u, v, w, p, q, r, phi, psi, theta, X, Y, Z]
    u = [delta_A, delta_E, delta_R]

Frames (ERRATA, "6DOF equations"): body axes x forward, y right, z down; Earth axes NED with
``Z`` down, so the altitude is ``h = -Z``; Euler angles in the 3-2-1 (psi, theta, phi) sequence.
All quantities are SI: m, m/s, rad, rad/s.
"""

U, V, W, P, Q, R, PHI, PSI, THETA, X, Y, Z = range(12)
N_STATES = 12

DA, DE, DR = range(3)
N_INPUTS = 3

STATE_NAMES = ("u", "v", "w", "p", "q", "r", "phi", "psi", "theta", "X", "Y", "Z")
STATE_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad", "rad", "rad", "m", "m", "m")
INPUT_NAMES = ("delta_A", "delta_E", "delta_R")
INPUT_UNITS = ("rad", "rad", "rad")

__all__ = [
    "U",
    "V",
    "W",
    "P",
    "Q",
    "R",
    "PHI",
    "PSI",
    "THETA",
    "X",
    "Y",
    "Z",
    "N_STATES",
    "DA",
    "DE",
    "DR",
    "N_INPUTS",
    "STATE_NAMES",
    "STATE_UNITS",
    "INPUT_NAMES",
    "INPUT_UNITS",
]
