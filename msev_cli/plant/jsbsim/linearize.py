"""The linearisation of a JSBSim flight for Fig. 14: central differences of JSBSim's own state
derivative on a forked copy (:class:`Linearization`, which :class:`~msev_cli.plant.jsbsim.fdm.Flight`
inherits).

JSBSim's state cannot be set but through its initial conditions, so each side of a difference
restarts the copy there and lets the engines and the flight-control system settle, as JSBSim's
``FGStateSpace::run`` does; the derivative is JSBSim's ``accelerations/*`` and ``velocities/*``.
"""

from __future__ import annotations

import pickle

import numpy as np

from ... import state as st
from .fork import fork_finish, fork_start, quiet
from .units import FT

__all__ = [
    "ELEVATOR_STEP",
    "JACOBIAN_STEP",
    "LINEARIZATION_METHOD",
    "LINEARIZE_TIMEOUT",
    "LONGITUDINAL",
    "Linearization",
    "SETTLE_MAX",
    "SETTLE_TOL",
]

#: Seconds a linearisation (:meth:`Flight.jacobian` in a forked copy) may take before it is
#: given up (its time constant is then NaN): a guard, not a limit met. It takes 5–10 ms of CPU
#: (12 restarts) besides the fork. JSBSim 1.3.3's own FGLinearization, which msev used before,
#: took 1–17 s and at some states never returned: FGStateSpace::numericalJacobian wraps a
#: difference of derivatives with ``while (diff > pi) diff -= 2 pi``, which does not end for a
#: huge one.
LINEARIZE_TIMEOUT = 60.0

#: What /linearization@method records.
LINEARIZATION_METHOD = (
    "central differences of JSBSim's state derivative on forked copies (eq. 29 state, "
    "quasi-static engine and FCS)"
)

#: The states whose columns :meth:`Flight.jacobian` differences by default: the longitudinal
#: ones, u, w, q, theta and Z (X enters no equation: flat Earth, no loop on it). The lateral
#: states v, p, r, phi, psi and Y are held at the point (their columns zero, so their modes are
#: integrators, which the time constant leaves out): the c172x's asymmetric trim couples msev's
#: lateral position loop into the slow longitudinal modes, which the residue test of
#: :mod:`msev_cli.time_constants` would then not separate.
LONGITUDINAL = (st.U, st.W, st.Q, st.THETA, st.Z)
#: The steps of :meth:`Flight.jacobian`'s central differences, in the state order of eq. (29):
#: the body velocities as a fraction of the trimmed true airspeed, then p, q, r [rad/s],
#: phi, psi, theta [rad], X, Y, Z [m].
JACOBIAN_STEP = {"velocity_fraction": 1e-5, "rate": 1e-5, "angle": 1e-5, "position": 0.01}
#: The step of the elevator command ``fcs/elevator-cmd-norm`` (normalised) for b = df/d(delta_E).
ELEVATOR_STEP = 1e-5
#: Iterations of :meth:`Flight.settle` before a restart counts as failed, and its tolerance on
#: the change of the derivative (relative, plus the same absolute).
SETTLE_MAX, SETTLE_TOL = 50, 1e-12


class Linearization:
    """The linearisation methods of a :class:`~msev_cli.plant.jsbsim.fdm.Flight` (its ``fdm``,
    ``state()``, ``set_elevator``, ``trim_inputs`` and ``_run``)."""

    def derivative(self):
        """JSBSim's own derivative of the state of eq. (29) now, SI: ``accelerations/{u,v,w}dot``
        and ``{p,q,r}dot`` (body axes, relative to the Earth, as the state),
        ``velocities/{phi,psi,theta}dot``, the north and east velocities and −``h-dot``."""
        g = self.fdm.get_property_value
        return np.array([
            g("accelerations/udot-ft_sec2") * FT, g("accelerations/vdot-ft_sec2") * FT,
            g("accelerations/wdot-ft_sec2") * FT, g("accelerations/pdot-rad_sec2"),
            g("accelerations/qdot-rad_sec2"), g("accelerations/rdot-rad_sec2"),
            g("velocities/phidot-rad_sec"), g("velocities/psidot-rad_sec"),
            g("velocities/thetadot-rad_sec"), g("velocities/v-north-fps") * FT,
            g("velocities/v-east-fps") * FT, -g("velocities/h-dot-fps") * FT,
        ])  # fmt: skip

    def restart(self, x, de, position):
        """Put the flight at the state ``x`` of eq. (29) (SI) with the elevator command ``de``
        and return the settled derivative there (:meth:`settle`; None if it did not settle).

        JSBSim's state cannot be set but through its initial conditions: ``ic/`` (the geodetic
        ``position = (latitude, longitude)`` [rad] and the altitude −Z, then the Euler angles,
        then the body velocities and rates) and ``run_ic``, which moves JSBSim's from-start origin
        to the aircraft; ``msev/y-origin-ft`` keeps Y for the lateral loop. X is not set (no
        equation has it). The flight is changed: call it on a forked copy."""
        fdm = self.fdm
        self.set_elevator(de)
        fdm["msev/y-origin-ft"] = x[st.Y] / FT
        fdm["ic/lat-geod-rad"], fdm["ic/long-gc-rad"] = position
        fdm["ic/h-sl-ft"] = -x[st.Z] / FT
        for axis in ("north", "east", "down"):
            fdm[f"ic/vw-{axis}-fps"] = fdm[f"atmosphere/wind-{axis}-fps"]
        for prop, i in (("ic/phi-rad", st.PHI), ("ic/theta-rad", st.THETA),
                        ("ic/psi-true-rad", st.PSI), ("ic/u-fps", st.U), ("ic/v-fps", st.V),
                        ("ic/w-fps", st.W)):  # fmt: skip
            fdm[prop] = x[i] / FT if i in (st.U, st.V, st.W) else x[i]
        for prop, i in (("ic/p-rad_sec", st.P), ("ic/q-rad_sec", st.Q), ("ic/r-rad_sec", st.R)):
            fdm[prop] = x[i]
        with quiet():
            fdm.run_ic()
        return self.settle()

    def settle(self):
        """The derivative once the engines and the flight-control system have settled at the
        state now (JSBSim's ``FGStateSpace::run``, bounded): the engines' steady state
        (``FGPropulsion::GetSteadyState``) and one step without integration in JSBSim's trim
        mode, in which actuators and rate limits reach their input at once, repeated until the
        derivative changes by at most :data:`SETTLE_TOL`; None after :data:`SETTLE_MAX`
        repetitions or on a non-finite value."""
        fdm, prop = self.fdm, self.fdm.get_propulsion()
        f = self.derivative()
        for _ in range(SETTLE_MAX):
            prop.get_steady_state()
            fdm.set_trim_status(True)
            fdm.suspend_integration()
            try:
                self._run()
            finally:
                fdm.set_trim_status(False)
                fdm.resume_integration()
            new = self.derivative()
            if not np.all(np.isfinite(new)):
                return None
            if np.all(np.abs(new - f) <= SETTLE_TOL * (1.0 + np.abs(new))):
                return new
            f = new
        return None

    def jacobian_steps(self):
        """The steps of :meth:`jacobian` for this flight (:data:`JACOBIAN_STEP`), state order."""
        s = JACOBIAN_STEP
        v = s["velocity_fraction"] * self.trim_inputs["airspeed_fps"] * FT
        return np.array([v, v, v, s["rate"], s["rate"], s["rate"], s["angle"], s["angle"],
                         s["angle"], s["position"], s["position"], s["position"]])  # fmt: skip

    def jacobian(self, states=LONGITUDINAL, steps=None, de_step=ELEVATOR_STEP, scheme="central"):
        """``(A, b)``: the Jacobian ``A = df/dx`` (12, 12) of the state derivative of eq. (29)
        and ``b = df/d(delta_E)`` (12,) of the elevator command at the flight's state now.

        The columns of ``states`` (default :data:`LONGITUDINAL`; the others are zero) and ``b``
        are central differences ``(f(x + h e_j) - f(x - h e_j)) / 2h`` (``scheme="forward"``:
        ``(f(x + h e_j) - f(x)) / h``, for the tests), each ``f`` from :meth:`restart`, with
        the steps ``steps`` (default :meth:`jacobian_steps`) and ``de_step``. msev's inner
        loops and the aircraft's flight-control system are closed, as in the loop; the engines
        and the FCS are at their steady state for each state (as in JSBSim's FGLinearization).
        None if a restart did not settle. The flight is changed: call it on a forked copy
        (:meth:`linearize_start`)."""
        g = self.fdm.get_property_value
        x0 = self.state()
        de0 = g("fcs/elevator-cmd-norm")
        position = (g("position/lat-geod-rad"), g("position/long-gc-rad"))
        h = self.jacobian_steps() if steps is None else np.asarray(steps, dtype=float)

        def f(dx=None, dde=0.0):
            return self.restart(x0 if dx is None else x0 + dx, de0 + dde, position)

        base = f() if scheme == "forward" else None
        if scheme == "forward" and base is None:
            return None
        A, b = np.zeros((st.N_STATES, st.N_STATES)), np.zeros(st.N_STATES)
        columns = [(int(j), h[j]) for j in states] + [(None, de_step)]
        for j, step in columns:
            dx = np.zeros(st.N_STATES)
            if j is None:
                plus = f(dde=step)
                minus = base if scheme == "forward" else f(dde=-step)
            else:
                dx[j] = step
                plus = f(dx)
                minus = base if scheme == "forward" else f(-dx)
            if plus is None or minus is None:
                return None
            col = (plus - minus) / (step if scheme == "forward" else 2.0 * step)
            if j is None:
                b = col
            else:
                A[:, j] = col
        return A, b

    def linearize_start(self, de=None):
        """Start :meth:`jacobian` of the flight now in a forked copy (with the elevator command
        ``de`` there, unless None); see :meth:`linearize_finish`."""

        def work():
            if de is not None:
                self.set_elevator(de)
            result = self.jacobian()
            return pickle.dumps(None if result is None else tuple(np.asarray(m) for m in result))

        return fork_start(work)

    @staticmethod
    def linearize_finish(handle, timeout=LINEARIZE_TIMEOUT):
        """``(A, b)`` of :meth:`jacobian`, or None if it failed or took more than ``timeout``
        seconds (see :data:`LINEARIZE_TIMEOUT`)."""
        data = fork_finish(handle, timeout)
        return pickle.loads(data) if data else None
