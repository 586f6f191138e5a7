"""The scenario's events on a JSBSim truth (``kind: jsbsim``): what each quantity edits in the
truth's sanitized copy, and what it sets while the truth flies (docs/aircraft.md, *Scenario events
on JSBSim*).

The quantities, their rules and their columns in the log are those of both aircraft kinds
(:data:`msev_cli.plant.scenario.FLIGHT_QUANTITIES`), as on the Aerosonde.
Every quantity is set relative to the truth as the run started (after the ``mismatch``); the
model flight, the nominal control and the prior never see an event. The truth's copy gets the
edits of the quantities its scenario names only (:func:`edit_copy`), each neutral until an event
(the same bits as the unedited aircraft, ``tests/test_jsbsim_scenario.py``):

``mass_scale`` s (> 0)
    At the event's sample the mass becomes s·m(t_e) and the inertia tensor about the CG s·J(t_e),
    the CG unchanged: the aircraft as it is at t_e, every part's density times s (the Aerosonde's
    fixed geometry). JSBSim has no writable empty weight or base inertia
    (``FGMassBalance::bind`` ties ``inertia/empty-weight-lbs`` read-only), so the change is
    :data:`OFFSETS`' point masses (``msev scenario``), whose weights of either sign give the mass,
    first moment and inertia wanted (:func:`arrangement`; ``FGMassBalance::Run`` sums them with
    the rest). The fuel burns on: m(t) − (1 − s)·m(t_e), as on the Aerosonde; the tanks'
    inertia follows the fuel, not the scale.
``cg_shift`` [Δx, Δy, Δz] (m, body axes x forward, y right, z down)
    The CG moves by Δr from where it is at the event, the mass and the inertia tensor about the CG
    unchanged (the same point masses). JSBSim takes every moment about the CG it computes
    (``FGForce::GetBodyForces``: the aerodynamic reference point's and the thrusters' arms from
    ``FGMassBalance::StructuralToBody``), so the aerodynamic forces, acting at the unchanged
    reference point, pitch the aircraft about the new CG. JSBSim takes the tanks' inertia about
    the CG of the step before (``FGPropulsion::CalculateTankInertias``), so the inertia is the
    wanted one from the second step after the event on.
``elevator_effectiveness`` η (≥ 0)
    Inside ``<aerodynamics>`` every reference to the elevator's position (:data:`ELEVATOR`) reads
    a copy times ``msev/elevator-effectiveness`` (an aerodynamics pre-function, evaluated each
    step after the flight-control system, ``FGAerodynamics::Run``): the aerodynamic effect of the
    applied deflection, the FCS and its actuator unchanged. An aircraft whose coefficients are
    linear in the deflection (the c172x's C_Lδe, C_Dδe, C_mδe) gets each δe term × η; one whose
    tables take the deflection as an independent variable (the f16's C_L, C_D, C_m of α and δh)
    flies the effective deflection η·δ.
``thrust_scale`` s (≥ 0)
    Per engine, an ``<external_reactions>`` force of (``msev/thrust-scale`` − 1) ×
    ``propulsion/engine[i]/thrust-lbs`` along the thruster's axis at its acting location
    (``FGExternalForce``, evaluated after the propulsion in the same step): the thrust × s with its
    arm, the propeller's torque and gyroscopic moments unchanged. The location (with the
    P-factor's shift, ``FGPropeller::Calculate``) and the axis (``pitch-angle-rad``,
    ``yaw-angle-rad``) are copied by a ``<system>`` before the propulsion, so one JSBSim step
    late; a thruster with a fixed ``<pointing>`` keeps the axis of its file.

The JSBSim facts are from JSBSim's source (``src/models/FGMassBalance.cpp``,
``FGExternalForce.cpp``, ``FGAerodynamics.cpp``, ``FGFCS.cpp``, ``propulsion/FGThruster.cpp``,
``FGForce.cpp``). Nothing here imports jsbsim: the edits are XML, the events properties.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET

import numpy as np

from ...errors import ConfigError
from ..scenario import FLIGHT_COLUMNS, FLIGHT_QUANTITIES, FLIGHT_UNITS
from .units import FT, INCH

__all__ = ["COLUMNS", "QUANTITIES", "UNITS", "TruthEvents", "arrangement", "check_aircraft",
           "edit_copy", "mass_properties"]  # fmt: skip

#: The quantities and their rules (:func:`msev_cli.plant.scenario.validate`): both aircraft kinds'.
QUANTITIES = FLIGHT_QUANTITIES

#: The quantities' columns of the log's ``/scenario/events``, and their units.
COLUMNS, UNITS = FLIGHT_COLUMNS, FLIGHT_UNITS

#: The quantities that the point masses of :data:`OFFSETS` carry.
MASS_QUANTITIES = ("mass_scale", "cg_shift")

#: JSBSim's pounds per slug (``FGJSBBase::slugtolb``), with which it turns weights into masses.
SLUG_TO_LB = 32.174049

#: The elevator's position properties (``FGFCS::bind``) that an aircraft's aerodynamics may read,
#: each replaced there by ``msev/effective/<name>``, the property × the effectiveness.
ELEVATOR = ("fcs/elevator-pos-rad", "fcs/elevator-pos-deg", "fcs/elevator-pos-norm",
            "fcs/mag-elevator-pos-rad")  # fmt: skip

#: The properties of the events (their neutral value 1 is in the edited copy).
EFFECTIVENESS, THRUST_SCALE = "msev/elevator-effectiveness", "msev/thrust-scale"

#: The directions, from the target CG, of the point masses that carry the mass events, in units of
#: the radius of gyration (:func:`arrangement`): the CG, ± each body axis and three diagonals.
#: Their 10 weights give any mass, first moment (3) and inertia tensor (6).
OFFSETS = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1],
                    [0, 0, -1], [1, 1, 0], [1, 0, 1], [0, 1, 1]], dtype=float)  # fmt: skip
OFFSETS[7:] /= math.sqrt(2.0)

#: The name of the point masses of :data:`OFFSETS` in the mass balance.
POINT_MASSES = "msev scenario"


def _sub(parent, tag, text=None, **attrs):
    element = ET.SubElement(parent, tag, attrs)
    if text is not None:
        element.text = str(text)
    return element


def _function(parent, body, name=None):
    """A ``<function>`` (named ``name``, if given) under ``parent`` whose body is the XML text
    ``body``."""
    element = _sub(parent, "function", **({} if name is None else {"name": name}))
    element.append(ET.fromstring(body))
    return element


def _prop(name):
    return f"<property>{name}</property>"


def elevator_references(root):
    """The properties of :data:`ELEVATOR` that the aircraft's ``<aerodynamics>`` reads (the
    elements whose text is one, or its negation), in :data:`ELEVATOR`'s order."""
    aero = root.find("aerodynamics")
    seen = set()
    for element in () if aero is None else aero.iter():
        text = (element.text or "").strip().lstrip("-")
        if text in ELEVATOR:
            seen.add(text)
    return [p for p in ELEVATOR if p in seen]


def _effective(name):
    return "msev/effective/" + name.split("/", 1)[1]


def _edit_elevator(root):
    """``elevator_effectiveness``: the aerodynamics reads the effective positions."""
    aero = root.find("aerodynamics")
    used = elevator_references(root)
    for element in aero.iter():
        text = (element.text or "").strip()
        bare = text.lstrip("-")
        if bare in used:
            element.text = text[: len(text) - len(bare)] + _effective(bare)
    # first, before any pre-function that reads them; the property with its neutral value
    head = ET.Element("head")
    _sub(head, "property", EFFECTIVENESS, value="1")
    for name in used:
        _function(head, f"<product>{_prop(name)}{_prop(EFFECTIVENESS)}</product>", _effective(name))
    aero[:0] = list(head)


def _edit_thrust(root):
    """``thrust_scale``: an external force per engine, and the system that puts it on its
    thruster's acting location and axis. Returns that ``<system>``."""
    reactions = root.find("external_reactions")
    if reactions is None:
        reactions = _sub(root, "external_reactions")
    _sub(reactions, "property", THRUST_SCALE, value="1")
    system = ET.Element("system", {"name": "msev thrust scale"})
    channel = _sub(system, "channel", name="msev thrust scale")
    for i, engine_element in enumerate(root.findall("./propulsion/engine")):
        name, engine = f"msev-thrust-{i}", f"propulsion/engine[{i}]"
        force = _sub(reactions, "force", name=name, frame="BODY")
        magnitude = (f"<product><difference>{_prop(THRUST_SCALE)}<value>1</value></difference>"
                     f"{_prop(engine + '/thrust-lbs')}</product>")  # fmt: skip
        _function(force, magnitude)
        pointing = engine_element.find("./thruster/pointing")
        axis = [1.0, 0.0, 0.0] if pointing is None else [float(pointing.findtext(a, "0"))
                                                         for a in "xyz"]  # fmt: skip
        location, direction = _sub(force, "location", unit="IN"), _sub(force, "direction")
        for a, value in zip("xyz", axis, strict=True):
            _sub(location, a, 0)
            _sub(direction, a, value)
        for a in "xyz":
            _fcs_copy(channel, f"msev/thrust-{i}/location-{a}-in", _prop(f"{engine}/{a}-position"),
                      f"external_reactions/{name}/location-{a}-in")  # fmt: skip
        if pointing is None:  # the thruster's x axis, FGForce::UpdateCustomTransformMatrix
            pitch, yaw = _prop(engine + "/pitch-angle-rad"), _prop(engine + "/yaw-angle-rad")
            axes = {"x": f"<product><cos>{pitch}</cos><cos>{yaw}</cos></product>",
                    "y": f"<product><cos>{pitch}</cos><sin>{yaw}</sin></product>",
                    "z": f"<product><value>-1</value><sin>{pitch}</sin></product>"}  # fmt: skip
            for axis, expr in axes.items():
                _fcs_copy(channel, f"msev/thrust-{i}/{axis}", expr,
                          f"external_reactions/{name}/{axis}")  # fmt: skip
    return system


def _fcs_copy(channel, name, expr, target):
    """An ``<fcs_function>`` ``name`` of ``channel`` that writes ``expr`` into ``target`` each
    step."""
    component = _sub(channel, "fcs_function", name=name)
    _function(component, expr)
    _sub(component, "output", target)


def _edit_masses(root):
    """``mass_scale``, ``cg_shift``: the point masses of :data:`OFFSETS`, of weight 0."""
    balance = root.find("mass_balance")
    for i in range(len(OFFSETS)):
        mass = _sub(balance, "pointmass", name=f"{POINT_MASSES} {i}")
        _sub(mass, "weight", 0, unit="LBS")
        location = _sub(mass, "location", unit="IN")
        for axis in "xyz":
            _sub(location, axis, 0)


def edit_copy(root, quantities, after):
    """Edit the sanitized copy's main element ``root`` for the scenario's ``quantities`` (the
    names its events set; nothing for none): the point masses (appended to the mass balance), the
    effective elevator, the external forces and their ``<system>`` (inserted after the element
    ``after``, msev's inner loops). Every edit is neutral until an event sets its property."""
    quantities = set(quantities)
    if quantities & set(MASS_QUANTITIES):
        _edit_masses(root)
    if "elevator_effectiveness" in quantities:
        _edit_elevator(root)
    if "thrust_scale" in quantities:
        system = _edit_thrust(root)
        root.insert(list(root).index(after) + 1, system)


def check_aircraft(events, path):
    """Refuse, in one line, an event that the aircraft of the main file ``path`` cannot fly:
    ``elevator_effectiveness`` where its aerodynamics reads no elevator position
    (:data:`ELEVATOR`), ``thrust_scale`` where it has no engine."""
    needs = {"elevator_effectiveness", "thrust_scale"}
    if not needs & {name for event in events for name in event}:
        return
    root = ET.parse(path).getroot()
    refused = {
        "elevator_effectiveness": None if elevator_references(root) else
        f"the aerodynamics of {path.stem} read no elevator position ({', '.join(ELEVATOR)})",
        "thrust_scale": None if root.findall("./propulsion/engine") else
        f"{path.stem} has no engine",
    }  # fmt: skip
    for i, event in enumerate(events):
        for name in needs & set(event):
            if refused[name]:
                raise ConfigError(f"scenario.events[{i}].{name}", event[name], refused[name])


# --- the mass events ----------------------------------------------------------------------------


def _body(structural):
    """A point of JSBSim's structural frame (in; x aft, y right, z up) in body axes (ft; x
    forward, y right, z down), both from the structural origin (``StructuralToBody``)."""
    s = np.asarray(structural, dtype=float)
    return np.array([-s[..., 0], s[..., 1], -s[..., 2]]).T * (INCH / FT)


def _structural(body):
    """The inverse of :func:`_body`."""
    b = np.asarray(body, dtype=float) * (FT / INCH)
    return np.array([-b[..., 0], b[..., 1], -b[..., 2]]).T


def _tensor(masses, arms):
    """Σ m (|r|² E − r rᵀ): the inertia of point masses ``masses`` at the arms ``arms`` (n, 3)."""
    arms = np.atleast_2d(arms)
    outer = arms[:, :, None] * arms[:, None, :]
    square = np.einsum("ij,ij->i", arms, arms)[:, None, None] * np.eye(3)
    return np.einsum("i,ijk->jk", np.atleast_1d(masses), square - outer)


def mass_properties(fdm, indices):
    """``(M, c, J)`` of the aircraft without the point masses ``indices``: the mass [slug], the CG
    (body axes, ft from the structural origin) and the inertia tensor about it [slug ft²], from
    JSBSim's totals (``inertia/mass-slugs``, ``cg-*-in``, ``FGMassBalance::GetJ``) less those
    point masses (their weights and locations, ``inertia/pointmass-*``)."""
    mass = fdm["inertia/mass-slugs"]
    cg = _body([fdm[f"inertia/cg-{a}-in"] for a in "xyz"])
    with warnings.catch_warnings():  # jsbsim's binding returns a numpy.matrix
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        inertia = np.array(fdm.get_mass_balance().get_J(), dtype=float)
    m = np.array([fdm[f"inertia/pointmass-weight-lbs[{i}]"] for i in indices]) / SLUG_TO_LB
    at = _body([[fdm[f"inertia/pointmass-location-{a}-inches[{i}]"] for a in "XYZ"]
                for i in indices]) if len(indices) else np.zeros((0, 3))  # fmt: skip
    base = mass - m.sum()
    c = (mass * cg - m @ at) / base
    J = inertia + _tensor(mass, cg - c) - _tensor(m, at - c)
    return base, c, J


def arrangement(base, change, shift):
    """The point masses of :data:`OFFSETS` that turn the aircraft ``base`` = ``(M, c, J)``
    (:func:`mass_properties`) into mass M + Δm, CG c + Δr and inertia J + ΔJ about it.

    Parameters
    ----------
    base : tuple
        ``(M, c, J)``: slug, body axes ft, slug ft².
    change : tuple
        ``(Δm, ΔJ)`` [slug, slug ft²].
    shift : array_like
        Δr, body axes [ft].

    Returns
    -------
    masses : ndarray, shape (10,)
        Their masses [slug], of either sign.
    points : ndarray, shape (10, 3)
        Their locations, body axes ft from the structural origin: c + Δr + a·OFFSETS, a the
        aircraft's radius of gyration √(tr J / 2M).

    Notes
    -----
    About the new CG c′ = c + Δr: Σ mᵢ = Δm; Σ mᵢ rᵢ = M·Δr (the first moment of the aircraft,
    −M·(c − c′), cancelled); Σ mᵢ (|rᵢ|² E − rᵢrᵢᵀ) = ΔJ − M (|Δr|² E − Δr Δrᵀ) (the parallel-axis
    term of the aircraft about c′ taken back). Ten linear equations in the ten masses.
    """
    mass, c, J = base
    dm, dJ = change
    shift = np.asarray(shift, dtype=float)
    a = math.sqrt(np.trace(J) / (2.0 * mass))
    rows = [np.ones(len(OFFSETS)), *OFFSETS.T]
    tensors = np.array([_tensor(1.0, u) for u in OFFSETS])
    pairs = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    rows += [tensors[:, i, j] for i, j in pairs]
    wanted = dJ - _tensor(mass, shift)
    rhs = [dm, *(mass * shift / a), *(wanted[i, j] / a**2 for i, j in pairs)]
    masses = np.linalg.solve(np.array(rows), np.array(rhs))
    return masses, c + shift + a * OFFSETS


class TruthEvents:
    """The scenario's events on one truth :class:`~msev_cli.plant.jsbsim.fdm.Flight`, whose copy
    was edited for them (:func:`edit_copy`): each event's quantities set as JSBSim properties.

    Parameters
    ----------
    flight : Flight
        The truth, loaded with the scenario's quantities.
    """

    def __init__(self, flight):
        self.flight = flight
        last = flight.point_mass_index  # msev's mismatch, after the scenario's point masses
        self.indices = list(range(last - len(OFFSETS), last)) if flight.scenario_masses else []
        #: (Δm, ΔJ) of the last mass_scale event, and Δr [ft] of the last cg_shift event
        self.change = (0.0, np.zeros((3, 3)))
        self.shift = np.zeros(3)

    def act(self, events):
        """Set the quantities of ``events`` (validated, acting together, in order) on the truth
        before its next sample."""
        fdm, masses, scale = self.flight.fdm, False, None
        for event in events:
            for name, value in event.items():
                if name == "mass_scale":
                    scale, masses = value, True
                elif name == "cg_shift":
                    self.shift, masses = np.asarray(value, dtype=float) / FT, True
                elif name == "elevator_effectiveness":
                    fdm[EFFECTIVENESS] = value
                elif name == "thrust_scale":
                    fdm[THRUST_SCALE] = value
        if masses:
            base = mass_properties(fdm, self.indices)
            if scale is not None:
                self.change = ((scale - 1.0) * base[0], (scale - 1.0) * base[2])
            weights, points = arrangement(base, self.change, self.shift)
            for i, m, at in zip(self.indices, weights, _structural(points), strict=True):
                fdm[f"inertia/pointmass-weight-lbs[{i}]"] = m * SLUG_TO_LB
                for axis, value in zip("XYZ", at, strict=True):
                    fdm[f"inertia/pointmass-location-{axis}-inches[{i}]"] = value
