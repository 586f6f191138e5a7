"""The true JSBSim aircraft's linear model as the loop flies it: the truth of the model error
(:mod:`msev_cli.model_error`; docs/model.md, the health of the adaptive loop).

As for msev's own aircraft (:mod:`msev_cli.plant.aircraft.reference`), the truth at step k is
the true aircraft in force there, linearised, from the elevator command to Z, held over T with
a zero-order hold, its first M Markov parameters (:func:`~msev_cli.plant.flight.zoh_markov`,
which both kinds share). On JSBSim:

- **linearised in the loop**, at the case's own truth as it flies (its state x(k), the command
  δE(k) of the sample, its fuel and the scenario's events so far), by the central differences
  of Fig. 14 (:meth:`~msev_cli.plant.jsbsim.fdm.Flight.jacobian`: msev's inner loops and the
  aircraft's FCS closed, the engines and the FCS quasi-static, the lateral states held) in a
  forked copy, so that the flight is left as it was (:mod:`~msev_cli.plant.jsbsim.fork`);
- **at the points** k = 0, stride, 2·stride, … (``plant.linearization.stride``) and at k_e + 1
  after each sample k_e at which events act (the plant at step k is the one flown over sample
  k − 1: :meth:`~msev_cli.plant.scenario.Schedule.regimes`), each point **held** until the next
  (frozen-time);
- **from the elevator command to Z**: u(k) = δE(k) − δE_nom(k) (``fcs/elevator-cmd-norm``,
  units "1") and y(k) = Z(k) − Z_ref(k) (m, Z down), the ARMAX model's quantities with their
  signs. The elevator's actuator is the aircraft's FCS, at its steady state in the
  linearisation (no lag in series).

A linearisation takes 5–10 ms of CPU in its copy, beside the flight (at most :data:`JOBS` at a
time); a point that fails (:meth:`~msev_cli.plant.jsbsim.linearize.Linearization.linearize_finish`:
None) is NaN until the next one.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ... import state as st
from ..flight import zoh_markov
from ..scenario import Schedule

__all__ = ["JOBS", "TruthLinearizations", "linearization_points", "markov_of"]

#: Linearisations in their forked copies at a time, beside the flight.
JOBS = 2


def markov_of(linearization, T, length):
    """The first ``length`` Markov parameters from the elevator command to Z of a linearisation
    ``(A, b)`` (eq. 29's state, ``b`` of the elevator command) held over T; NaN for None.

    Returns
    -------
    ndarray, shape (length,)
        In m per unit of ``fcs/elevator-cmd-norm``.
    """
    if linearization is None:
        return np.full(int(length), np.nan)
    A, b = linearization
    return zoh_markov(A, b, np.eye(st.N_STATES)[st.Z], T, length)


def linearization_points(samples, stride, events, T):
    """The samples at which the truth is linearised: every ``stride``-th from 0 and k_e + 1 after
    each event's sample k_e, below ``samples``, increasing."""
    points = set(range(0, int(samples), int(stride)))
    points.update(k + 1 for k in Schedule(events, T).samples if k + 1 < samples)
    return sorted(points)


class TruthLinearizations:
    """The linearisations of one case's truth, started in the loop and collected after it.

    Parameters
    ----------
    points : list of int
        :func:`linearization_points`.
    """

    def __init__(self, points):
        self.points = frozenset(points)
        self._pending, self._found = deque(), {}

    def start(self, k, flight, de):
        """At sample k (before its events act and it is flown): linearise ``flight`` with the
        elevator command ``de`` in a forked copy if k is a point."""
        if k in self.points:
            self._pending.append((k, flight.linearize_start(de)))
            self._collect(JOBS - 1)

    def _collect(self, limit):
        from .fdm import Flight

        while len(self._pending) > limit:
            k, handle = self._pending.popleft()
            self._found[k] = Flight.linearize_finish(handle)

    def markov(self, samples, T, length):
        """The truth's Markov parameters at every step, each point's held until the next:
        (``samples``, ``length``), NaN before the first point and from a failed one."""
        self._collect(0)
        out = np.full((int(samples), int(length)), np.nan)
        points = sorted(self._found)
        for i, k in enumerate(points):
            end = points[i + 1] if i + 1 < len(points) else int(samples)
            out[k:end] = markov_of(self._found[k], T, length)
        return out

    def discard(self):
        """Wait for the copies still running and forget them (the case is over)."""
        self._collect(0)
        self._found.clear()
