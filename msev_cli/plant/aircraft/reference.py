"""The true aircraft's linear model along the nominal trajectory: the truth of the model error
(:mod:`msev_cli.model_error`; docs/model.md, the health of the adaptive loop).

The aircraft has no true ARMAX parameters: it is nonlinear and of order 12. The nearest linear
truth of the ARMAX model of the deviations is the truth's linearisation about the nominal
trajectory. At each step k:

- **the true aircraft in force**: the model with the ``mismatch`` (or ``truth``), with the
  scenario's events that produced y(k) applied (:meth:`~msev_cli.plant.scenario.Schedule.regimes`:
  from the step after an event's sample on; the parameter vector of
  :func:`~msev_cli.plant.aircraft.scenario.event_params`, as the loop flies it);
- **linearised at the nominal point** (t_k = kT for the mass schedule, x_nom(k), u_nom(k)) with
  the thrust rule and the lateral inner loop closed, as Fig. 14 linearises the model
  (:func:`~msev_cli.plant.aircraft.linearize.closed_loop_jacobians`); with a servo
  (``plant.actuator``), its linear lag dδ/dt = (δ_c − δ)/τ in series (its rate limit left out);
- **from the elevator command to Z**: the input column δE and the output row e_Z. These are the
  ARMAX model's own quantities: y(k) = Z(k) − Z_ref(k) (NED, Z down, in m) and u(k) = δE(k) −
  δE_nom(k) (rad), deviations from the same nominal point with the same signs;
- **discretised with a zero-order hold** at T (:func:`~msev_cli.plant.flight.discretize`,
  Van Loan's exact exponential; the input is held over each sample, as the loop holds it), and
  its first M Markov parameters h(j) = c·Ad^(j−1)·bd taken. Z integrates the vertical speed, so
  Ad has an eigenvalue 1 that the response from δE to Z sees: h(j) tends to a constant, the
  altitude an elevator pulse leaves, and M is finite for that reason.

Frozen-time: the truth at step k is the linear time-invariant model of that point, as the
estimate Θ̂(k) is one of its time. It costs about 0.12 ms of CPU a step (the Jacobians and the
exponential of a 13 × 13 matrix, with one BLAS thread as msev runs), 0.13–0.16 s for the 1200
steps of the default run, so it is computed once per true aircraft, nominal trajectory, actuator
and scenario, and kept on disk (``cache_dir/truth-markov-<key>.npz``: 2 ms to find and load) and
in the process (a Monte Carlo worker's seeds share it).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np

from ... import state as st
from ..flight import zoh_markov
from ..scenario import Schedule
from . import scenario as truth_events
from .linearize import closed_loop_jacobians

__all__ = ["FORMAT", "SOURCES", "load_or_compute", "markov_at", "parameter_regimes", "truth_markov"]

#: The format of the cached arrays.
FORMAT = 1

#: What :func:`load_or_compute` computed in this process, by its key (a few entries).
_MEMO: dict = {}


def parameter_regimes(base, events, T):
    """The true aircraft's parameter vector in force at each step, as (first step, vector) pairs
    (:meth:`~msev_cli.plant.scenario.Schedule.regimes`): ``base`` from step 0, then after each
    event's sample k_e the vector of the quantities' new values from step k_e + 1 on."""

    def update(values, due, k):
        for event in due:
            values = truth_events.updated(values, event, k * T)
        return values

    regimes = Schedule(events, T).regimes(dict(truth_events.INITIAL), update)
    return [(first, truth_events.event_params(base, values)) for first, values in regimes]


def markov_at(t, x, u, params, T, actuator, length):
    """The first ``length`` Markov parameters from the elevator command to Z of the aircraft of
    ``params`` linearised at (``t``, ``x``, ``u``) and held over T (see the module).

    Parameters
    ----------
    t : float
        Time [s] (the mass schedule).
    x : ndarray, shape (12,)
        The state of eq. (29).
    u : ndarray, shape (3,)
        The commanded surfaces.
    params : ndarray
        The aircraft's parameter vector.
    T : float
        Sampling period [s].
    actuator : ndarray, shape (3,)
        The elevator's actuator (:func:`~msev_cli.plant.aircraft.loop.actuator_vector`): with
        a servo, its lag of time constant ``actuator[2]`` is in series.
    length : int
        M.

    Returns
    -------
    ndarray, shape (M,)
        In m/rad.
    """
    A, B = closed_loop_jacobians(t, x, u, params)
    b, c = B[:, st.DE], np.eye(st.N_STATES)[st.Z]
    if actuator[0]:
        tau = float(actuator[2])
        A = np.block([[A, b[:, None]], [np.zeros((1, st.N_STATES)), -np.ones((1, 1)) / tau]])
        b, c = np.r_[np.zeros(st.N_STATES), 1.0 / tau], np.r_[c, 0.0]
    return zoh_markov(A, b, c, T, length)


def truth_markov(aircraft, nominal, T, samples, events, actuator, length):
    """The truth's Markov parameters at every step (:func:`markov_at` at the nominal point with
    the vector of :func:`parameter_regimes`): shape (``samples``, M); NaN from the first
    nominal sample that is not finite."""
    out = np.full((int(samples), int(length)), np.nan)
    regimes = parameter_regimes(aircraft.params, events, T)
    starts = [first for first, _ in regimes]
    for k in range(int(samples)):
        x, u = nominal.x[k], nominal.u[k]
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            break
        params = regimes[int(np.searchsorted(starts, k, side="right")) - 1][1]
        out[k] = markov_at(k * T, x, u, params, T, actuator, length)
    return out


#: The sources whose code :func:`truth_markov` runs, relative to the package: this module and
#: what it imports at module level, transitively (:func:`msev_cli.cache.module_sources`, which
#: tests/test_model_error.py checks this against; listed, since finding them parses every file,
#: 20-40 ms, and a run's cache key needs them).
SOURCES = (
    "errors.py", "failures.py", "model_error.py", "plant/aircraft/aerosonde.py",
    "plant/aircraft/dop853_tableau.py", "plant/aircraft/integrate.py", "plant/aircraft/jit.py",
    "plant/aircraft/linearize.py", "plant/aircraft/params.py", "plant/aircraft/reference.py",
    "plant/aircraft/rigid_body.py", "plant/aircraft/scenario.py", "plant/flight.py",
    "plant/loop.py", "plant/scenario.py", "state.py", "validators.py",
)  # fmt: skip


@functools.cache
def _code():
    """The fingerprint of :data:`SOURCES`, once per process."""
    from ...cache import code_fingerprint

    top = Path(__file__).resolve().parents[2]
    return code_fingerprint([top / name for name in SOURCES])


def _key(aircraft, nominal, T, samples, events, actuator, length):
    """SHA-256 key of everything :func:`truth_markov` depends on: the true aircraft's vector,
    the nominal trajectory's samples, T, K, the events, the actuator, M and this code."""
    from ...cache import content_key

    K = int(samples)

    def digest(a):
        return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()

    return content_key({
        "format": FORMAT, "params": digest(aircraft.params), "x": digest(nominal.x[:K]),
        "u": digest(nominal.u[:K]), "T": float(T), "samples": K, "events": list(events),
        "actuator": [float(v) for v in actuator], "length": int(length),
        "code": _code(),
    })  # fmt: skip


def load_or_compute(aircraft, nominal, T, samples, events, actuator, length, cache_dir=None):
    """:func:`truth_markov`, from this process's memory, from ``cache_dir``, or computed (and
    then stored there, when given).

    Returns
    -------
    ndarray, shape (``samples``, M)
        Shared: not to be changed.
    """
    from ...cache import atomic_savez, load_npz

    key = _key(aircraft, nominal, T, samples, events, actuator, length)
    if key in _MEMO:
        return _MEMO[key]
    path = None if cache_dir is None else Path(cache_dir) / f"truth-markov-{key}.npz"
    cached = None if path is None else load_npz(path)
    if cached is not None:
        markov = cached["markov"]
    else:
        markov = truth_markov(aircraft, nominal, T, samples, events, actuator, length)
        if path is not None:
            atomic_savez(path, markov=markov)
    if len(_MEMO) >= 4:
        _MEMO.clear()
    _MEMO[key] = markov
    return markov
