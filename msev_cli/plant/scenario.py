"""Scenarios: events that change the *true* plant during a run (the ``scenario`` section).

A scenario is a name and a list of events; each event is a time ``t`` [s] and the quantities it
sets, ``{t: 300.0, mass_scale: 0.8}``. What each quantity means belongs to the plant kind (the
aircraft's :mod:`msev_cli.plant.aircraft.scenario`, the ARMAX plant's
:mod:`msev_cli.plant.armax.scenario`); this module holds what every kind shares:

- :func:`validate`: the section checked before any work, with the kind's quantities and their
  rules; a bad event stops with one line (:class:`~msev_cli.errors.ConfigError`);
- :func:`event_sample`: the sample from which an event acts;
- :class:`Schedule`: the events of one case, grouped by that sample, for a loop plant;
- :func:`events_table`: the events as the log's ``/scenario/events`` table.

**When an event acts.** An event at ``t`` acts from the first sample k_e with k_e·T ≥ t on: the
plant's sample k_e (from k_e·T to (k_e + 1)·T) is the first flown with the new values, so the
output y(k_e) is still that of the plant before the event and every output before it is bitwise
that of the run without events. The time must lie in the run: 0 < t ≤ (K − 1)·T.

**What an event sets.** Every quantity is *set* by an event, relative to the true plant at the
start of the run (after the configured ``mismatch``), not to the value before the event: ``{t:
300, elevator_effectiveness: 0.5}`` then ``{t: 400, elevator_effectiveness: 1.0}`` is an
elevator that loses half its effect and gets it back. A quantity that an event does not name
keeps the value it has. Events at the same sample act together, in the order listed.

Nothing here loads numba or SciPy: it runs when a configuration is validated.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..validators import as_finite, did_you_mean, unknown_key_rule

__all__ = ["CALM", "FLIGHT_COLUMNS", "FLIGHT_QUANTITIES", "FLIGHT_UNITS", "Schedule", "event_sample",
           "events_table", "validate"]  # fmt: skip

#: The scenario of a run without events (``conf/scenario/calm.yaml``).
CALM = {"name": "calm", "events": []}

#: The keys of the section.
KEYS = ("name", "events")

#: Relative tolerance of :func:`event_sample` on t / T (a time that is a sample's, up to round-off).
_TIME_TOLERANCE = 1e-9


def event_sample(t, T):
    """The first sample k with k·T ≥ ``t`` (to round-off): the sample from which an event at
    ``t`` acts."""
    return max(0, math.ceil(float(t) / float(T) - _TIME_TOLERANCE))


def validate(section, quantities, samples, T, kind):
    """The ``scenario`` section checked and normalised.

    Parameters
    ----------
    section : Mapping or None
        The section as composed (None: :data:`CALM`).
    quantities : Mapping
        The plant kind's quantities: name -> ``check(key, value) -> value``, which returns the
        value normalised (a float, a list of floats) or raises :class:`ConfigError` naming
        ``key``.
    samples : int
        K, the run's samples.
    T : float
        The sampling period [s].
    kind : str
        The plant kind, for the message of an unknown quantity.

    Returns
    -------
    dict
        ``name`` (str) and ``events``: a list of ``{"t": float, <quantity>: value, ...}`` sorted by
        time (events at the same time in the order given).

    Raises
    ------
    ConfigError
        An unknown key, a name that is not a string, an event that is no mapping, a time outside
        the run, an unknown quantity, an event without a quantity, or a value its rule refuses.
    """
    if section is None:
        return {"name": CALM["name"], "events": []}
    if not isinstance(section, Mapping):
        raise ConfigError("scenario", section, "must be a mapping with name and events")
    for key in section:
        if key not in KEYS:
            raise ConfigError(f"scenario.{key}", section[key],
                              unknown_key_rule(key, KEYS, prefix="scenario."))  # fmt: skip
    name = section.get("name", CALM["name"])
    if not isinstance(name, str) or not name.strip():
        raise ConfigError("scenario.name", name, "must be a non-empty string")
    events = section.get("events")
    events = [] if events is None else events
    if isinstance(events, (str, bytes, Mapping)) or not isinstance(events, Sequence):
        raise ConfigError(
            "scenario.events", events, "must be a list of events {t: s, <quantity>: value}"
        )
    last = (int(samples) - 1) * float(T)
    out = []
    for i, event in enumerate(events):
        key = f"scenario.events[{i}]"
        if not isinstance(event, Mapping):
            raise ConfigError(key, event, "must be a mapping {t: s, <quantity>: value, ...}")
        rule = f"must be a time in the run: 0 < t <= (samples - 1) * T = {last:g} s"
        t = as_finite(f"{key}.t", event.get("t"), rule)
        if not 0.0 < t <= last * (1.0 + _TIME_TOLERANCE):
            raise ConfigError(f"{key}.t", event.get("t"), rule)
        normal = {"t": t}
        for name_q, value in event.items():
            if name_q == "t":
                continue
            if name_q not in quantities:
                known = sorted(quantities)
                if not known:
                    raise ConfigError(f"{key}.{name_q}", value,
                                      f"plant kind {kind} has no scenario quantities")  # fmt: skip
                hint = did_you_mean(str(name_q), known)
                raise ConfigError(f"{key}.{name_q}", value,
                                  f"unknown quantity{'; ' + hint if hint else ''} (plant kind "
                                  f"{kind} has {', '.join(known)})")  # fmt: skip
            normal[str(name_q)] = quantities[name_q](f"{key}.{name_q}", value)
        if len(normal) == 1:
            raise ConfigError(
                key, dict(event), f"sets no quantity (one of {', '.join(sorted(quantities))})"
            )
        out.append(normal)
    out.sort(key=lambda e: e["t"])  # stable: events at one time keep their order
    return {"name": name, "events": out}


def scale_rule(minimum_open=False):
    """A quantity's rule for a scale: a finite float >= 0 (> 0 with ``minimum_open``)."""
    text = "must be a finite number > 0" if minimum_open else "must be a finite number >= 0"

    def check(key, value):
        number = as_finite(key, value, text)
        if number < 0.0 or (minimum_open and number == 0.0):
            raise ConfigError(key, value, text)
        return number

    return check


def vector_rule(length, what):
    """A quantity's rule for a list of ``length`` finite floats (``what``: their meaning, for the
    message)."""
    text = f"must be a list of {length} finite numbers ({what})"

    def check(key, value):
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
            raise ConfigError(key, value, text)
        if len(value) != length:
            raise ConfigError(key, list(value), text)
        return [as_finite(key, v, text) for v in value]

    return check


#: The quantities of both aircraft kinds (``aircraft`` and ``jsbsim``) and their rules (what
#: each changes is the kind's: :mod:`msev_cli.plant.aircraft.scenario`,
#: :mod:`msev_cli.plant.jsbsim.scenario`).
FLIGHT_QUANTITIES = {
    "mass_scale": scale_rule(minimum_open=True),
    "cg_shift": vector_rule(3, "the CG's shift [m] in body axes x forward, y right, z down"),
    "elevator_effectiveness": scale_rule(),
    "thrust_scale": scale_rule(),
}

#: The aircraft quantities' columns of the log's ``/scenario/events``, and their units.
FLIGHT_COLUMNS = (
    ("mass_scale", "mass_scale"),
    ("cg_shift", "cg_shift_x,cg_shift_y,cg_shift_z"),
    ("elevator_effectiveness", "elevator_effectiveness"),
    ("thrust_scale", "thrust_scale"),
)
FLIGHT_UNITS = ("1", "m", "m", "m", "1", "1")


class Schedule:
    """The events of one case for a loop plant: grouped by the sample from which they act.

    Parameters
    ----------
    events : list of dict
        The validated scenario's ``events``.
    T : float
        The sampling period [s].

    Attributes
    ----------
    samples : list of int
        The distinct samples k_e at which events act, increasing.
    """

    def __init__(self, events, T):
        groups = {}
        for event in events:
            groups.setdefault(event_sample(event["t"], T), []).append(event)
        self.samples = sorted(groups)
        self._groups = groups

    def first(self):
        """The first sample at which an event acts, or −1 (none): a loop plant's compiled
        sample stops there (its ``NEEDS_PYTHON``)."""
        return self.samples[0] if self.samples else -1

    def due(self, k):
        """The events that act from sample ``k`` (empty when none does)."""
        return self._groups.get(int(k), [])

    def after(self, k):
        """The next sample after ``k`` at which an event acts, or −1."""
        later = [s for s in self.samples if s > k]
        return later[0] if later else -1

    def regimes(self, initial, update):
        """The true plant in force at each step, for the health measures against the truth.

        The plant at step k is the one whose equation produced the output y(k), the plant flown
        over sample k − 1: ``initial`` from step 0 on, then after each sample k_e at which
        events act (y(k_e) is still the old plant's) ``update(plant, events, k_e)`` from step
        k_e + 1 on.

        Parameters
        ----------
        initial : object
            The plant before any event, in the kind's form (its coefficients, its quantities).
        update : callable
            ``update(plant, events, k_e) -> plant``: the plant after the events that act from
            sample k_e (a list, in the order given), without changing its argument.

        Returns
        -------
        list of (int, object)
            (first step, plant) pairs, the first steps increasing from 0.
        """
        out = [(0, initial)]
        for k in self.samples:
            out.append((k + 1, update(out[-1][1], self.due(k), k)))
        return out


def events_table(events, columns, T):
    """The events as the log's ``/scenario/events``: a float64 table, one row per event.

    Parameters
    ----------
    events : list of dict
        The validated scenario's events.
    columns : list of (str, str)
        The kind's quantity columns after ``t`` and ``sample``: (quantity, its column names
        joined by ``,`` for a vector, e.g. ``("cg_shift", "cg_shift_x,cg_shift_y,cg_shift_z")``).
    T : float

    Returns
    -------
    table : ndarray, shape (E, 2 + C)
        Per event: t [s], the sample k_e from which it acts, and each column's value; NaN where
        the event does not set that quantity.
    names : list of str
        The column names: ``t``, ``sample`` and the quantities' columns.
    """
    names = ["t", "sample"]
    spans = []
    for quantity, cols in columns:
        parts = cols.split(",")
        spans.append((quantity, len(names), len(parts)))
        names += parts
    table = np.full((len(events), len(names)), np.nan)
    for row, event in zip(table, events, strict=True):
        row[0], row[1] = event["t"], event_sample(event["t"], T)
        for quantity, start, width in spans:
            if quantity in event:
                row[start : start + width] = np.asarray(event[quantity], dtype=float)
    return table, names
