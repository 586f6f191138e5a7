"""One JSBSim aircraft, loaded as a good citizen, trimmed by JSBSim, read in the state of eq. (29).

:class:`Flight` wraps a ``jsbsim.FGFDMExec``:

Loading
    The aircraft's directory is copied into a temporary directory, and the copy of its main XML
    file is edited: the top-level ``<input>`` and ``<output>`` directives are removed (the 737
    binds TCP port 5137 and UDP port 5139; the c172x and the f16 write CSV files into JSBSim's root
    directory, which is the installed package), msev's inner loops (:func:`inner_loops_xml`) are
    added as a ``<system>``, and a point mass of weight 0 (``msev mismatch``) is added to the mass
    balance, for the truth's mismatch; a truth whose scenario has events gets the edits of their
    quantities, neutral until an event (:mod:`~msev_cli.plant.jsbsim.scenario`). JSBSim reads
    every file while loading; the copy is deleted at once. Nothing is written anywhere else, and no port is opened.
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

import math
import shutil
import struct
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ... import state as st
from ...errors import MsevError
from .fork import fork_finish, fork_start, quiet
from .linearize import Linearization
from .scenario import MASS_QUANTITIES, edit_copy
from .units import FT, INCH, LB

__all__ = ["Flight", "TrimError", "inner_loops_xml", "sanitized_copy"]

#: The name of msev's point mass in the mass balance (the truth's mismatch).
POINT_MASS = "msev mismatch"
#: The reasons of :meth:`Flight.domain_error`.
DOMAIN_REASONS = {
    1: "a state is not finite",
    2: "the true airspeed fell below plant.domain.min_airspeed",
    3: "|theta| exceeded plant.domain.max_theta_deg",
    4: "the angle of attack exceeded plant.domain.max_alpha_deg",
}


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


def sanitized_copy(aircraft, source_dir, dest, hysteresis=True, quantities=()):
    """Copy ``source_dir/<aircraft>`` into ``dest/<aircraft>`` and edit the copy's main XML file:
    no top-level ``<input>``/``<output>`` (ports, sockets, CSV files), msev's inner loops as a
    ``<system>`` (before the first system, autopilot or flight control, so that they act in the
    same step) and msev's point mass of weight 0, the last; without ``hysteresis``, no actuator's
    ``<hysteresis_width>`` (the c172x's elevator ignores any command change below 0.05 rad of
    surface, 0.1 of ``elevator-cmd-norm``); for a truth's scenario, the edits of its
    ``quantities`` (:func:`msev_cli.plant.jsbsim.scenario.edit_copy`). Returns the number of
    engines."""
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
    inner = ET.Element("system", {"file": "msev_inner_loops"})
    root.insert(at, inner)
    edit_copy(root, quantities, after=inner)
    balance = root.find("mass_balance")
    mass = ET.SubElement(balance, "pointmass", {"name": POINT_MASS})
    ET.SubElement(mass, "weight", {"unit": "LBS"}).text = "0"
    loc = ET.SubElement(mass, "location", {"unit": "IN"})
    for axis in ("x", "y", "z"):
        ET.SubElement(loc, axis).text = "0"
    tree.write(path)
    return engines


class Flight(Linearization):
    """A loaded JSBSim aircraft flying under msev's inner loops (see the module docstring).

    Parameters
    ----------
    section : dict
        A ``kind: jsbsim`` section as :func:`msev_cli.plant.jsbsim.config.validate_plant`
        returns it.
    T : float
        Sampling period [s]; one sample is ``T * rate`` JSBSim steps.
    quantities : iterable of str
        A truth's scenario quantities, whose edits its copy gets (none: the aircraft as it is).
    """

    def __init__(self, section, T, quantities=()):
        import jsbsim

        from .config import aircraft_file

        self.section, self.T = section, float(T)
        self.aircraft = section["aircraft"]
        self.steps = int(round(self.T * section["rate"]))
        source = aircraft_file(self.aircraft, section["aircraft_dir"]).parent.parent
        jsbsim.FGJSBBase().debug_lvl = 0
        with tempfile.TemporaryDirectory(prefix="msev-jsbsim-") as tmp, quiet():
            self.engines = sanitized_copy(
                self.aircraft, source, tmp, section["actuator_hysteresis"], quantities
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
        #: whether the mass balance has the scenario's point masses, before msev's mismatch
        self.scenario_masses = bool(set(quantities) & set(MASS_QUANTITIES))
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

    def advance_mean(self, prop):
        """Fly one sampling period as :meth:`advance` does; return its domain error code and the
        mean of the property ``prop`` over its JSBSim steps (each step's value after it; NaN
        for a property the aircraft does not have)."""
        if not self.fdm.get_property_manager().hasNode(prop):
            return self.advance(1), math.nan
        run, g = self._run, self.fdm.get_property_value
        total = 0.0
        for _ in range(self.steps):
            run()
            total += g(prop)
        return self.domain_error(), total / self.steps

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
