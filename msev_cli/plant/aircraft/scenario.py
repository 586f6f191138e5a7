"""The scenario's events on the true aircraft (``kind: aircraft``): what each quantity changes in
the parameter vector that the compiled sample reads (docs/aircraft.md, *Scenario events*).

Every quantity is set relative to the true aircraft at the start of the run (the model with the
``mismatch``, or ``truth``); :func:`event_params` makes the vector of the quantities' current
values from that aircraft's vector, which it does not change (the model, the nominal control and
the prior never see an event):

``mass_scale`` s (> 0)
    From the event's sample time t_e on, the mass is m(t) − (1 − s)·m(t_e): the mass
    (1 − s)·m(t_e) is dropped (s < 1) or loaded (s > 1) at t_e, and the fuel burns on at the
    configured ``mass_rate``; its floor ``mass_min`` (the zero-fuel mass) moves by the same mass.
    The inertias stay proportional to the mass with the airframe's constant, J(t) = J·m(t)/m₀
    (the mass is spread as the airframe's: fixed geometry, as the mass schedule already assumes).
``cg_shift`` [Δx, Δy, Δz] (m, body axes)
    The centre of gravity moves by Δr from the aerodynamic reference point (where the model's
    moments are taken and the thrust acts); the moments about the CG become M − Δr × F, F the
    aerodynamic and propulsive force (gravity acts at the CG). The inertias about the CG are
    kept (the parallel-axis term of a few cm, m·|Δr|² ≈ 0.03 kg m² for 5 cm, is neglected), and
    the position state stays that of the CG.
``elevator_effectiveness`` η (≥ 0)
    C_Lδe, C_Dδe and C_mδe times η: the aerodynamic effect of the applied deflection (0: no
    effect, an elevator lost). The actuator and its bound are unchanged.
``thrust_scale`` s (≥ 0)
    The propeller's thrust coefficients C_T0, C_T1, C_T2 times s: the thrust times s at every
    shaft speed, the torque (the motor's load) unchanged.

Nothing here loads numba: it is imported to validate a configuration.
"""

from __future__ import annotations

from ..scenario import FLIGHT_COLUMNS, FLIGHT_QUANTITIES, FLIGHT_UNITS
from . import params as layout

__all__ = ["COLUMNS", "INITIAL", "QUANTITIES", "event_params", "mass_at"]

#: The aircraft's quantities and their rules (:func:`msev_cli.plant.scenario.validate`).
QUANTITIES = FLIGHT_QUANTITIES

#: The quantities' columns of the log's ``/scenario/events``, and their units.
COLUMNS, UNITS = FLIGHT_COLUMNS, FLIGHT_UNITS

#: The quantities' values before any event: ``mass_scale`` as (s, t_e).
INITIAL = {"mass_scale": (1.0, 0.0), "cg_shift": (0.0, 0.0, 0.0), "elevator_effectiveness": 1.0,
           "thrust_scale": 1.0}  # fmt: skip

_ELEVATOR = (layout.CL_DE, layout.CD_DE, layout.CM_DE)
_THRUST = (layout.CT_0, layout.CT_1, layout.CT_2)
_INERTIA = (layout.JX, layout.JY, layout.JZ, layout.JXZ)


def mass_at(t, params):
    """The mass schedule's m(t) of a parameter vector: max(m₀ + ṁ·t, m_min) [kg] (as the compiled
    :func:`~msev_cli.plant.aircraft.integrate.mass_properties`)."""
    return max(params[layout.MASS] + params[layout.MASS_RATE] * t, params[layout.MASS_MIN])


def updated(values, event, t_event):
    """The quantities' values after ``event`` (a validated event) acting at the sample time
    ``t_event`` [s]."""
    out = dict(values)
    for name, value in event.items():
        if name == "mass_scale":
            out[name] = (float(value), float(t_event))
        elif name == "cg_shift":
            out[name] = tuple(float(v) for v in value)
        elif name != "t":
            out[name] = float(value)
    return out


def event_params(base, values):
    """The true aircraft's parameter vector with the quantities' ``values`` (see the module).

    Parameters
    ----------
    base : ndarray
        The true aircraft's vector at the start of the run (not changed).
    values : dict
        The quantities' current values, keyed as :data:`INITIAL`.

    Returns
    -------
    ndarray
        A new vector; every entry that no quantity changes is bitwise ``base``'s, and so is the
        whole vector for :data:`INITIAL`.
    """
    p = base.copy()
    scale, t_event = values["mass_scale"]
    dropped = (1.0 - scale) * mass_at(t_event, base)
    p[layout.MASS] = base[layout.MASS] - dropped
    p[layout.MASS_MIN] = base[layout.MASS_MIN] - dropped
    ratio = p[layout.MASS] / base[layout.MASS]
    for i in _INERTIA:
        p[i] = base[i] * ratio
    p[layout.CG_X], p[layout.CG_Y], p[layout.CG_Z] = values["cg_shift"]
    for i in _ELEVATOR:
        p[i] = base[i] * values["elevator_effectiveness"]
    for i in _THRUST:
        p[i] = base[i] * values["thrust_scale"]
    return p
