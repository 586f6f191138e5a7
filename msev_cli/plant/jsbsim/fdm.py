"""One JSBSim aircraft, loaded as a good citizen, trimmed by JSBSim, read in the state of eq. (29).

:class:`Flight` wraps a ``jsbsim.FGFDMExec``:

Loading
    The aircraft's directory is copied into a temporary directory, and the copy of its main XML
    file is edited: the top-level ``<input>`` and ``<output>`` directives are removed (the 737
    binds TCP port 5137 and UDP port 5139; the c172x and the f16 write CSV files into JSBSim's root
    directory, which is the installed package), msev's inner loops (:func:`inner_loops_xml`) are
    added as a ``<system>``, and a point mass of weight 0 (``msev mismatch``) is added to the mass
    balance, for the truth's mismatch. JSBSim reads every file while loading; the copy is deleted
    at once. Nothing is written anywhere else, and no port is opened.
Trim
    JSBSim's own trim (``simulation/do_simple_trim = 1``) in wings-level flight at a true airspeed
    and altitude, heading north; a failure raises :class:`TrimError`, one line naming the
    aircraft and the condition.
State
    :meth:`Flight.state`: ``[u, v, w, p, q, r, phi, psi, theta, X, Y, Z]`` in SI (eq. 29), from
    ``velocities/{u,v,w}-fps`` (body axes, relative to the Earth), ``velocities/{p,q,r}-rad_sec``,
    ``attitude/{phi,psi,theta}-rad`` (ψ wrapped to (−π, π]), ``position/from-start-neu-{n,e}-ft``
    and ``Z = −position/h-sl-meters``.
Prediction
    JSBSim has no snapshot: :meth:`Flight.predict` forks the process, flies the candidate in the
    child and sends back X and Z through a pipe. The child starts from a bitwise copy of the
    parent's whole state (engines, flight-control filters, integrator histories), so the
    prediction is exactly what the parent would fly (``tests/test_jsbsim.py``).
Linearisation
    :meth:`Flight.jacobian`, in a forked copy (:meth:`Flight.linearize_start`): msev's own
    central differences of JSBSim's state derivative (``accelerations/*`` and the kinematics) in
    the state of eq. (29), each side restarted through JSBSim's initial conditions and settled
    (:meth:`Flight.restart`, :meth:`Flight.settle`). JSBSim's own ``FGLinearization`` is not
    used: at some states it never returns (:data:`LINEARIZE_TIMEOUT`).

:func:`jsbsim` is imported inside the functions that need it: validating a configuration never
loads it. See ``docs/aircraft.md`` (JSBSim).
"""

from __future__ import annotations

import contextlib
import math
import os
import pickle
import shutil
import struct
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ... import state as st
from ...errors import MsevError

__all__ = ["FT", "Flight", "TrimError", "inner_loops_xml", "sanitized_copy"]

#: metres per foot
FT = 0.3048
#: kilograms per pound (mass)
LB = 0.45359237
#: metres per inch
INCH = 0.0254
#: The name of msev's point mass in the mass balance (the truth's mismatch).
POINT_MASS = "msev mismatch"
#: The reasons of :meth:`Flight.domain_error`.
DOMAIN_REASONS = {
    1: "a state is not finite",
    2: "the true airspeed fell below plant.domain.min_airspeed",
    3: "|theta| exceeded plant.domain.max_theta_deg",
    4: "the angle of attack exceeded plant.domain.max_alpha_deg",
}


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


class TrimError(MsevError):
    """JSBSim's trim failed: the message names the aircraft and the flight condition."""


def inner_loops_xml(engines):
    """msev's inner loops as a JSBSim ``<system>``: wings level and lateral position hold on the
    aileron, a yaw damper on the rudder, an autothrottle on the true airspeed (every engine).

    Proportional laws on measured states only, so that a linearisation sees static feedback::

        phi_cmd  = clip(-(k_y Y + k_ydot dY/dt), ±phi_cmd_max)                 (SI)
        delta_A  = clip(aileron_trim + k_phi (phi_cmd - phi) - k_p p, ±1)
        delta_R  = clip(rudder_trim + k_r r, ±1)
        throttle = clip(throttle_ref + k_v (V_ref - V_t), throttle_min, throttle_max)

    Their outputs replace the pilot's commands only while ``msev/enabled`` > 0 (off during the
    trim, which moves those commands itself). Y is ``position/from-start-neu-e-ft`` plus
    ``msev/y-origin-ft`` (0): a restart through the initial conditions moves JSBSim's from-start
    origin to the aircraft, and :meth:`Flight.restart` keeps Y with it.
    """

    def fn(name, expr, lo, hi):
        return (f'    <fcs_function name="msev/{name}">\n      <function>{expr}</function>\n'
                f"      <clipto><min>{lo}</min><max>{hi}</max></clipto>\n    </fcs_function>\n")  # fmt: skip

    def out(name, target):
        return (f'    <switch name="msev/{name}-out">\n      <default value="{target}"/>\n'
                f'      <test value="msev/{name}">msev/enabled GT 0</test>\n'
                f"      <output>{target}</output>\n    </switch>\n")  # fmt: skip

    props = ["enabled", "k-phi", "k-p", "k-y", "k-ydot", "k-r", "aileron-trim", "rudder-trim",
             "k-v", "airspeed-ref-fps", "throttle-ref", "throttle-min", "y-origin-ft"]  # fmt: skip
    head = "".join(f'  <property value="0">msev/{p}</property>\n' for p in props)
    head += '  <property value="0.35">msev/phi-cmd-max</property>\n'
    head += '  <property value="1">msev/throttle-max</property>\n'
    p = "<property>{}</property>".format
    phi_cmd = (f"<product><value>-{FT}</value><sum><product>{p('msev/k-y')}<sum>"
               f"{p('position/from-start-neu-e-ft')}{p('msev/y-origin-ft')}</sum></product>"
               f"<product>{p('msev/k-ydot')}{p('velocities/v-east-fps')}</product></sum>"
               "</product>")  # fmt: skip
    aileron = (f"<sum>{p('msev/aileron-trim')}<product>{p('msev/k-phi')}<difference>"
               f"{p('msev/phi-cmd-rad')}{p('attitude/phi-rad')}</difference></product><product>"
               f"<value>-1</value>{p('msev/k-p')}{p('velocities/p-rad_sec')}</product></sum>")  # fmt: skip
    rudder = (f"<sum>{p('msev/rudder-trim')}<product>{p('msev/k-r')}"
              f"{p('velocities/r-rad_sec')}</product></sum>")  # fmt: skip
    throttle = (f"<sum>{p('msev/throttle-ref')}<product>{p('msev/k-v')}<difference>"
                f"{p('msev/airspeed-ref-fps')}{p('velocities/vt-fps')}</difference></product></sum>")  # fmt: skip
    body = '  <channel name="msev lateral">\n'
    body += fn("phi-cmd-rad", phi_cmd, "-msev/phi-cmd-max", "msev/phi-cmd-max")
    body += fn("aileron-cmd-norm", aileron, -1, 1) + out("aileron-cmd-norm", "fcs/aileron-cmd-norm")
    body += fn("rudder-cmd-norm", rudder, -1, 1) + out("rudder-cmd-norm", "fcs/rudder-cmd-norm")
    body += '  </channel>\n  <channel name="msev autothrottle">\n'
    body += fn("throttle-cmd-norm", throttle, "msev/throttle-min", "msev/throttle-max")
    for i in range(max(int(engines), 1)):
        target = f"fcs/throttle-cmd-norm[{i}]" if i else "fcs/throttle-cmd-norm"
        body += out("throttle-cmd-norm", target).replace(
            'name="msev/throttle-cmd-norm-out"', f'name="msev/throttle-cmd-norm-out-{i}"'
        )
    body += "  </channel>\n"
    return f'<?xml version="1.0"?>\n<system name="msev inner loops">\n{head}{body}</system>\n'


def sanitized_copy(aircraft, source_dir, dest, hysteresis=True):
    """Copy ``source_dir/<aircraft>`` into ``dest/<aircraft>`` and edit the copy's main XML file:
    no top-level ``<input>``/``<output>`` (ports, sockets, CSV files), msev's inner loops as a
    ``<system>`` (before the first system, autopilot or flight control, so that they act in the
    same step) and msev's point mass of weight 0; without ``hysteresis``, no actuator's
    ``<hysteresis_width>`` (the c172x's elevator ignores any command change below 0.05 rad of
    surface, 0.1 of ``elevator-cmd-norm``). Returns the number of engines."""
    target = Path(dest) / aircraft
    shutil.copytree(Path(source_dir) / aircraft, target)
    path = target / f"{aircraft}.xml"
    tree = ET.parse(path)
    root = tree.getroot()
    for child in list(root):
        if child.tag in ("input", "output"):
            root.remove(child)
    if not hysteresis:
        for actuator in root.iter("actuator"):
            for width in actuator.findall("hysteresis_width"):
                actuator.remove(width)
    engines = len(root.findall("./propulsion/engine"))
    (target / "Systems").mkdir(exist_ok=True)
    (target / "Systems" / "msev_inner_loops.xml").write_text(inner_loops_xml(engines))
    at = next((i for i, c in enumerate(root) if c.tag in ("system", "autopilot", "flight_control")),
              len(root))  # fmt: skip
    root.insert(at, ET.Element("system", {"file": "msev_inner_loops"}))
    balance = root.find("mass_balance")
    mass = ET.SubElement(balance, "pointmass", {"name": POINT_MASS})
    ET.SubElement(mass, "weight", {"unit": "LBS"}).text = "0"
    loc = ET.SubElement(mass, "location", {"unit": "IN"})
    for axis in ("x", "y", "z"):
        ET.SubElement(loc, axis).text = "0"
    tree.write(path)
    return engines


@contextlib.contextmanager
def quiet():
    """Silence JSBSim's own messages on the standard output (it prints on some trim failures)."""
    import sys

    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (e.g. captured by pytest)
        yield
        return
    saved = os.dup(fd)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), fd)
        try:
            yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)


def _read_all(fd, deadline=None):
    """Everything until the end of ``fd``; None when ``deadline`` (``time.monotonic``) passed."""
    import select
    import time

    chunks = []
    try:
        while True:
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    return None
            chunk = os.read(fd, 65536)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)
    finally:
        os.close(fd)


def fork_start(work):
    """Run ``work() -> bytes`` in a forked child; returns ``(pid, fd)`` for :func:`fork_finish`."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 0
        try:
            os.close(r)
            data = work()
            view = memoryview(data)
            while view:
                view = view[os.write(w, view) :]
        except BaseException:  # noqa: BLE001 - the parent sees no data
            code = 1
        finally:
            os._exit(code)
    os.close(w)
    return pid, r


def fork_finish(handle, timeout=None):
    """The bytes the child of :func:`fork_start` sent (empty if it failed, or if it had not
    finished within ``timeout`` seconds: it is then killed)."""
    import signal
    import time

    pid, fd = handle
    data = _read_all(fd, None if timeout is None else time.monotonic() + timeout)
    if data is None:
        os.kill(pid, signal.SIGKILL)
        data = b""
    os.waitpid(pid, 0)
    return data


class Flight:
    """A loaded JSBSim aircraft flying under msev's inner loops (see the module docstring).

    Parameters
    ----------
    section : dict
        A ``kind: jsbsim`` section as :func:`msev_cli.plant.jsbsim.config.validate_plant`
        returns it.
    T : float
        Sampling period [s]; one sample is ``T * rate`` JSBSim steps.
    """

    def __init__(self, section, T):
        import jsbsim

        from .config import aircraft_file

        self.section, self.T = section, float(T)
        self.aircraft = section["aircraft"]
        self.steps = int(round(self.T * section["rate"]))
        source = aircraft_file(self.aircraft, section["aircraft_dir"]).parent.parent
        jsbsim.FGJSBBase().debug_lvl = 0
        with tempfile.TemporaryDirectory(prefix="msev-jsbsim-") as tmp, quiet():
            self.engines = sanitized_copy(
                self.aircraft, source, tmp, section["actuator_hysteresis"]
            )
            fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
            fdm.set_debug_level(0)
            fdm.set_aircraft_path(tmp)
            if not fdm.load_model(self.aircraft):
                raise MsevError(f"JSBSim could not load aircraft {self.aircraft!r} from {source}")
        fdm.set_dt(1.0 / section["rate"])
        self.fdm = fdm
        self._run = fdm.run
        index = [fdm[f"inertia/pointmass-weight-lbs[{i}]"] for i in range(64)
                 if fdm.get_property_manager().hasNode(f"inertia/pointmass-weight-lbs[{i}]")]  # fmt: skip
        self.point_mass_index = len(index) - 1
        self.trim_inputs = None
        #: X [m] of the start (the trajectory's first waypoint): JSBSim's X is from the start
        self.x_origin = 0.0
        domain = section["domain"]
        self._domain = (domain["min_airspeed"] / FT, math.radians(domain["max_theta_deg"]),
                        domain["max_alpha_deg"])  # fmt: skip

    # --- setting up -----------------------------------------------------------------------------

    def _initial_conditions(self, airspeed, altitude, psi=0.0):
        fdm = self.fdm
        fdm["ic/lat-geod-deg"] = 0.0  # position first: set after the speed it changes it
        fdm["ic/long-gc-deg"] = 0.0
        fdm["ic/h-sl-ft"] = altitude / FT
        fdm["ic/psi-true-deg"] = math.degrees(psi)
        fdm["ic/vt-fps"] = airspeed / FT
        fdm["ic/gamma-deg"] = 0.0
        fdm["propulsion/set-running"] = -1
        fdm.run_ic()

    def trim(self, airspeed, altitude):
        """JSBSim's trim in wings-level flight at ``airspeed`` (m/s, true) and ``altitude`` (m),
        heading north; then msev's inner loops are set up about the trimmed commands and engaged.

        Raises
        ------
        TrimError
            One line naming the aircraft and the condition.
        """
        import jsbsim

        self._initial_conditions(airspeed, altitude)
        try:
            with quiet():
                self.fdm["simulation/do_simple_trim"] = 1
        except jsbsim.TrimFailureError as exc:
            raise TrimError(
                f"JSBSim could not trim {self.aircraft} in level flight at {airspeed:g} m/s true "
                f"airspeed and {altitude:g} m ({exc}); change the preset's trajectory.airspeed "
                f"or trajectory.altitude0"
            ) from None
        self.trim_inputs = {name: self.fdm[prop] for name, prop in _TRIM_INPUTS.items()}
        self.trim_inputs["airspeed_fps"] = self.fdm["velocities/vt-fps"]
        self.trim_inputs["state"] = {p: self.fdm[p] for p in _IC_FROM.values()}
        self.engage()
        return self.trim_inputs

    def use_commands(self, trim_inputs):
        """Fly another flight's trimmed commands (the truth flies the model's): its elevator,
        pitch trim and throttle, and its inner loops' references."""
        fdm = self.fdm
        for name, prop in _TRIM_INPUTS.items():
            if name not in ("throttle", "aileron", "rudder"):
                fdm[prop] = trim_inputs[name]
        for i in range(max(self.engines, 1)):
            fdm[f"fcs/throttle-cmd-norm[{i}]" if i else "fcs/throttle-cmd-norm"] = trim_inputs[
                "throttle"
            ]
        own = self.trim_inputs
        self.trim_inputs = {**trim_inputs, "state": own["state"]}
        self.engage()

    def engage(self):
        """Set msev's inner loops about the trimmed commands, from the section, and engage them."""
        fdm, trim, sec = self.fdm, self.trim_inputs, self.section
        lat, thrust = sec["lateral"], sec["thrust"]
        on = lat["enabled"]
        for key in ("k_phi", "k_p", "k_y", "k_ydot", "k_r"):
            fdm[f"msev/{key.replace('_', '-')}"] = lat[key] if on else 0.0
        fdm["msev/phi-cmd-max"] = lat["phi_cmd_max"]
        fdm["msev/aileron-trim"] = trim["aileron"]
        fdm["msev/rudder-trim"] = trim["rudder"]
        fdm["msev/throttle-ref"] = trim["throttle"]
        fdm["msev/airspeed-ref-fps"] = trim["airspeed_fps"]
        fdm["msev/k-v"] = thrust["gain"] * FT if thrust["rule"] == "autothrottle" else 0.0
        fdm["msev/throttle-min"] = thrust["throttle_min"]
        fdm["msev/throttle-max"] = thrust["throttle_max"]
        fdm["msev/enabled"] = 1.0

    def freeze_fuel(self, frozen=True):
        """Freeze (or not) JSBSim's fuel consumption."""
        self.fdm["propulsion/fuel_freeze"] = 1.0 if frozen else 0.0

    def set_point_mass(self, mass, offset):
        """Put ``mass`` kg at ``offset`` m (body axes: x forward, y right, z down) from the
        current centre of gravity (JSBSim's structural frame: x aft, z up, in inches)."""
        fdm, i = self.fdm, self.point_mass_index
        cg = [fdm["inertia/cg-x-in"], fdm["inertia/cg-y-in"], fdm["inertia/cg-z-in"]]
        loc = (cg[0] - offset[0] / INCH, cg[1] + offset[1] / INCH, cg[2] - offset[2] / INCH)
        for axis, value in zip("XYZ", loc, strict=True):
            fdm[f"inertia/pointmass-location-{axis}-inches[{i}]"] = value
        self.set_point_mass_weight(mass)

    def set_point_mass_weight(self, mass):
        """Set the weight of msev's point mass to ``mass`` kg."""
        self.fdm[f"inertia/pointmass-weight-lbs[{self.point_mass_index}]"] = mass / LB

    @property
    def mass(self):
        """The current mass [kg], fuel and point masses included."""
        return self.fdm["inertia/mass-slugs"] * 14.593902937

    # --- flying ---------------------------------------------------------------------------------

    def state(self):
        """The state of eq. (29) in SI."""
        g = self.fdm.get_property_value
        psi = g("attitude/psi-rad")
        return np.array([
            g("velocities/u-fps") * FT, g("velocities/v-fps") * FT, g("velocities/w-fps") * FT,
            g("velocities/p-rad_sec"), g("velocities/q-rad_sec"), g("velocities/r-rad_sec"),
            g("attitude/phi-rad"), math.remainder(psi, 2.0 * math.pi), g("attitude/theta-rad"),
            self.x_origin + g("position/from-start-neu-n-ft") * FT,
            g("position/from-start-neu-e-ft") * FT, -g("position/h-sl-meters"),
        ])  # fmt: skip

    def inputs(self):
        """The commands [δA, δE, δR] (``fcs/*-cmd-norm``) and the throttle now."""
        g = self.fdm.get_property_value
        return (np.array([g("fcs/aileron-cmd-norm"), g("fcs/elevator-cmd-norm"),
                          g("fcs/rudder-cmd-norm")]), g("fcs/throttle-cmd-norm"))  # fmt: skip

    def set_elevator(self, de):
        """Command the elevator, ``fcs/elevator-cmd-norm``."""
        self.fdm["fcs/elevator-cmd-norm"] = de

    def set_gust(self, gust_body):
        """Hold the air-mass velocity ``gust_body`` (m/s, body axes) as JSBSim's gust, in NED."""
        x = self.state()
        ned = body_to_ned(x[st.PHI], x[st.THETA], x[st.PSI]) @ np.asarray(gust_body, float)
        fdm = self.fdm
        fdm["atmosphere/gust-north-fps"] = ned[0] / FT
        fdm["atmosphere/gust-east-fps"] = ned[1] / FT
        fdm["atmosphere/gust-down-fps"] = ned[2] / FT

    def advance(self, samples=1):
        """Fly ``samples`` sampling periods; return the first domain error code (0: none)."""
        run, steps = self._run, self.steps
        for _ in range(samples):
            for _ in range(steps):
                run()
            code = self.domain_error()
            if code:
                return code
        return 0

    def domain_error(self):
        """0 in the domain, else a code of :data:`DOMAIN_REASONS`."""
        g = self.fdm.get_property_value
        vt, theta, alpha = g("velocities/vt-fps"), g("attitude/theta-rad"), g("aero/alpha-deg")
        if not (math.isfinite(vt) and math.isfinite(theta) and math.isfinite(alpha)):
            return 1
        min_v, max_theta, max_alpha = self._domain
        if vt < min_v:
            return 2
        if abs(theta) > max_theta:
            return 3
        if alpha > max_alpha:
            return 4
        return 0

    def airspeed(self):
        """True airspeed [m/s]."""
        return self.fdm["velocities/vt-fps"] * FT

    # --- exact predictions: a forked copy ------------------------------------------------------

    def predict_start(self, de, horizon):
        """Start the prediction of holding δE = ``de`` for ``horizon`` samples in a forked copy;
        :meth:`predict_finish` returns its ``(X, Z)`` (NaN if it left the domain)."""

        def work():
            self.set_elevator(de)
            if self.advance(horizon):
                return struct.pack("2d", math.nan, math.nan)
            g = self.fdm.get_property_value
            x = self.x_origin + g("position/from-start-neu-n-ft") * FT
            return struct.pack("2d", x, -g("position/h-sl-meters"))

        return fork_start(work)

    @staticmethod
    def predict_finish(handle):
        data = fork_finish(handle)
        return struct.unpack("2d", data) if len(data) == 16 else (math.nan, math.nan)

    def predict(self, de, horizon):
        """``(X, Z)`` [m] after holding δE = ``de`` for ``horizon`` samples from now, flown in a
        forked copy of this flight (exact: the same bits as flying it here); NaN outside the
        domain. This flight is left as it was."""
        return self.predict_finish(self.predict_start(de, horizon))

    # --- linearisation: central differences on a forked copy -----------------------------------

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

    def linearize_start(self):
        """Start :meth:`jacobian` of the flight now in a forked copy; see
        :meth:`linearize_finish`."""

        def work():
            result = self.jacobian()
            return pickle.dumps(None if result is None else tuple(np.asarray(m) for m in result))

        return fork_start(work)

    @staticmethod
    def linearize_finish(handle, timeout=LINEARIZE_TIMEOUT):
        """``(A, b)`` of :meth:`jacobian`, or None if it failed or took more than ``timeout``
        seconds (see :data:`LINEARIZE_TIMEOUT`)."""
        data = fork_finish(handle, timeout)
        return pickle.loads(data) if data else None


#: The commands JSBSim's trim sets, as msev records them.
_TRIM_INPUTS = {
    "elevator": "fcs/elevator-cmd-norm",
    "pitch_trim": "fcs/pitch-trim-cmd-norm",
    "aileron": "fcs/aileron-cmd-norm",
    "rudder": "fcs/rudder-cmd-norm",
    "throttle": "fcs/throttle-cmd-norm",
}

#: Initial-condition properties of a restart -> the properties they are read from.
_IC_FROM = {
    "ic/h-sl-ft": "position/h-sl-ft",
    "ic/phi-rad": "attitude/phi-rad",
    "ic/theta-rad": "attitude/theta-rad",
    "ic/psi-true-rad": "attitude/psi-rad",
    "ic/u-fps": "velocities/u-fps",
    "ic/v-fps": "velocities/v-fps",
    "ic/w-fps": "velocities/w-fps",
    "ic/p-rad_sec": "velocities/p-rad_sec",
    "ic/q-rad_sec": "velocities/q-rad_sec",
    "ic/r-rad_sec": "velocities/r-rad_sec",
}


def body_to_ned(phi, theta, psi):
    """The rotation from body to NED axes (3-2-1 Euler angles ψ, θ, φ)."""
    cf, sf, ct, stt, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                               math.cos(psi), math.sin(psi))  # fmt: skip
    return np.array([
        [ct * cp, sf * stt * cp - cf * sp, cf * stt * cp + sf * sp],
        [ct * sp, sf * stt * sp + cf * cp, cf * stt * sp - sf * cp],
        [-stt, sf * ct, cf * ct],
    ])  # fmt: skip
