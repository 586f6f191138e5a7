"""What the two aircraft kinds (``aircraft`` and ``jsbsim``) share: their configuration sections,
the pipeline trajectory → nominal control (eq. 31) → prior model → log groups, and the loop plant
that tracks the nominal trajectory.

A kind supplies what differs: how its model computes the nominal control and the prior (each
kind's ``nominal`` and ``prior`` modules), how its truth flies one sample, and its own arrays.
Everything here is light to import: validating a configuration loads neither numba nor SciPy.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import state as st
from ..model_error import discrete_markov
from ..validators import as_float, as_int, as_mapping
from .loop import LoopPlant

__all__ = [
    "FlightLoopPlant",
    "SAMPLE_FLOATS",
    "SECTIONS",
    "default_samples",
    "discretize",
    "log_groups",
    "prepare_stages",
    "validate_prior",
    "validate_stages",
    "zoh_markov",
]

#: Sections an aircraft kind reads besides ``plant`` and ``truth``.
SECTIONS = ("trajectory", "nominal", "disturbance", "mismatch", "prior", "scenario")

#: float64 values per sample that an aircraft kind keeps per case (the state, the input, the
#: loop's arrays, the gusts, the random streams and the elevator actuator's arrays) and for the
#: whole run (the nominal state and input, the linearisation): the estimate of
#: :func:`msev_cli.memory.estimate`.
SAMPLE_FLOATS = (st.N_STATES + st.N_INPUTS + 4 + 3 + 3 + 4, st.N_STATES + st.N_INPUTS + 4 + 1)


def validate_prior(section):
    """The ``prior`` section (the offline identification of the prior model, :mod:`msev_cli.prior`)
    checked and normalised: ``samples`` ≥ 10, ``dither_std`` > 0, ``p0`` > 0 if given."""
    prior = as_mapping("prior", section)
    prior["samples"] = as_int("prior.samples", prior.get("samples"), minimum=10)
    prior["dither_std"] = as_float(
        "prior.dither_std", prior.get("dither_std"), low=0.0, low_open=True
    )
    if "p0" in prior:
        prior["p0"] = as_float("prior.p0", prior["p0"], low=0.0, low_open=True)
    return prior


def validate_stages(cfg: Mapping, trajectory: Mapping, nominal: Mapping) -> dict:
    """The stage sections of an aircraft kind, each checked and normalised: ``trajectory`` and
    ``nominal`` as the kind gives them (a JSBSim preset's trajectory, say), ``disturbance`` and
    ``prior`` from ``cfg``."""
    from .. import disturbances
    from ..nominal.settings import validate as validate_nominal
    from ..trajectory.settings import validate as validate_trajectory

    return {
        "trajectory": validate_trajectory(trajectory),
        "nominal": validate_nominal(nominal),
        "disturbance": disturbances.validate(as_mapping("disturbance", cfg.get("disturbance"))),
        "prior": validate_prior(cfg.get("prior")),
    }


def default_samples(trajectory):
    """The trajectory's default length, ``trajectory.samples`` of the section the kind reads."""
    return trajectory.get("samples") if isinstance(trajectory, Mapping) else None


def prepare_stages(trajectory, nominal_of, prior_of):
    """The pipeline of an aircraft kind: on the trajectory, the nominal control of eq. (31), then
    the prior model.

    Parameters
    ----------
    trajectory : msev_cli.trajectory.Trajectory
        The validated ``trajectory`` section's (``Trajectory.from_config``).
    nominal_of : callable
        ``nominal_of(trajectory) -> (NominalResult, cache_hit, key)``: the kind's nominal control
        on its model, and the key of everything it depends on.
    prior_of : callable
        ``prior_of(trajectory, nominal, key) -> (theta, time_constant, points, cache_hit)``: the
        kind's prior model and linearised time constants (``points``: the samples linearised, or
        None for every sample).

    Returns
    -------
    dict
        ``trajectory``, ``nominal``, ``nominal_hit``, ``theta_prior``, ``time_constant``,
        ``points`` and ``prior_hit``.

    Raises
    ------
    SimulationFailure
        The nominal control left the model's domain.
    """
    nominal, hit, key = nominal_of(trajectory)
    nominal.raise_if_failed()
    theta, tau, points, prior_hit = prior_of(trajectory, nominal, key)
    return {"trajectory": trajectory, "nominal": nominal, "nominal_hit": hit, "theta_prior": theta,
            "time_constant": tau, "points": points, "prior_hit": prior_hit}  # fmt: skip


def log_groups(ref, input_units, prior_section):
    """The run-level log groups and attributes of :func:`prepare_stages`'s result ``ref``:
    ``/nominal`` (its input in ``input_units``), ``/linearization``, ``/prior``."""
    groups = {
        **ref["nominal"].groups(input_units),
        "linearization/time_constant": (ref["time_constant"], "s"),
    }
    if ref["points"] is not None:
        groups["linearization/points"] = ref["points"]
    groups["prior/theta"] = (ref["theta_prior"], "1")
    attrs = {
        "nominal": {**ref["nominal"].attrs(), "cache_hit": bool(ref["nominal_hit"])},
        "prior": {"cache_hit": bool(ref["prior_hit"]), **prior_section},
    }
    return groups, attrs


class FlightLoopPlant(LoopPlant):
    """A true aircraft in the loop of Fig. 1, tracking the nominal trajectory.

    The output is the altitude deviation y(k) = Z(k) − Z_ref(k), where Z_ref is the nominal
    trajectory ``nominal.x[:, Z]`` that the nominal control produces on the model; the input
    deviation is the elevator's, δE(k) − δE_nom(k), after saturation. Every case starts from (or
    holds) the prior model identified offline on the model (:attr:`theta_prior`).

    A kind's subclass starts a case with :meth:`allocate` and sets the initial state ``_x[0]``;
    its :meth:`apply` fills ``_x[k + 1]``, ``_u[k]``, ``_saturated[k]`` and, in turbulence,
    ``_gust[k]``. :meth:`extra_arrays` adds its own arrays.
    """

    output_units = "m"
    input_symbol = r"$\delta_E$"
    units = {
        "x": "SI (state order of eq. 29)",
        "u": "input",
        "saturated": "1",
        "z_ref": "output",
        "z_meas": "output",
    }

    def __init__(self, nominal, theta_prior, turbulence_factory=None):
        super().__init__()
        self.nominal, self.theta_prior = nominal, theta_prior
        self.turbulence_factory = turbulence_factory
        self._first_gust = None
        self._notes = []

    def prior(self, order, adapts):
        return self.theta_prior

    def allocate(self, samples, streams):
        """The arrays of a case of ``samples`` steps, the reference, and the case's turbulence
        (from the ``turbulence`` random stream, the same in every case)."""
        K = samples
        self._x = np.full((K + 1, st.N_STATES), np.nan)
        self._u = np.full((K, st.N_INPUTS), np.nan)
        self._gust = np.zeros((K, 3))
        self._saturated = np.zeros(K, dtype=bool)
        self._z_ref = self.nominal.x[: K + 1, st.Z]
        self._turb = None
        if self.turbulence_factory is not None:
            self._turb = self.turbulence_factory(streams("turbulence"))

    def output(self, k):
        return float(self._x[k, st.Z] - self._z_ref[k])

    def extra_arrays(self):
        """The kind's own per-case arrays for the log (none by default)."""
        return {}

    def arrays(self):
        K = len(self._u)
        if self._first_gust is None:
            self._first_gust = self._gust
        if self._turb is not None:
            self._notes += [n for n in self._turb.notes if n not in self._notes]
        return {
            "x": self._x,
            "u": self._u,
            **self.extra_arrays(),
            "saturated": self._saturated.astype(np.float64),
            "z_ref": self._z_ref[:K],
        }

    def finish_case(self, arrays, metrics):
        """``z_meas`` = y + Z_ref (the measured altitude), and the agreement of the case's
        ARMAX time constant with the linearised model's (Fig. 14), for a model-based case."""
        from ..metrics import time_constant_agreement

        arrays["z_meas"] = arrays["y"] + arrays["z_ref"]
        if "time_constant" in arrays:
            tau_lin = self.groups["linearization/time_constant"][0][: len(arrays["y"])]
            metrics["time_constant_agreement"] = time_constant_agreement(
                arrays["time_constant"], tau_lin
            )

    def finish_run(self, cases):
        """The gusts of the first case, ``/disturbance/gust``, when there is turbulence, and the
        turbulence model's notes (an altitude beyond its range), each logged once as one line
        and recorded as the ``/disturbance`` attribute ``notes``."""
        if self.turbulence_factory is not None and self._first_gust is not None:
            self.groups["disturbance/gust"] = (self._first_gust, "m/s")
        if self._notes:
            import logging

            for note in self._notes:
                logging.getLogger("msev").warning("msev: note: %s", note)
            self.attrs["disturbance"] = {**self.attrs.get("disturbance", {}), "notes": self._notes}


def discretize(A, B, T):
    """Exact zero-order-hold discretisation: ``Ad = e^{A T}``, ``Bd = int_0^T e^{A s} ds B``.

    Computed as one matrix exponential of ``[[A, B], [0, 0]] T`` (Van Loan, IEEE TAC 23, 1978).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    T : float
        Sampling period [s], > 0.

    Returns
    -------
    Ad : ndarray, shape (n, n)
    Bd : ndarray, shape (n, m)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B[:, None]
    n, m = B.shape
    if not T > 0:
        from ..errors import ConfigError

        raise ConfigError("T", T, "sampling period must be > 0 s")
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    import scipy.linalg

    e = scipy.linalg.expm(big * T)
    return e[:n, :n], e[:n, n:]


def zoh_markov(A, b, c, T, length):
    """The first ``length`` Markov parameters h(j) = c·Ad^(j−1)·bd of the continuous linear
    system (``A``, ``b``, ``c``) held over T (:func:`discretize`): an aircraft's truth of the
    model error (:func:`msev_cli.model_error.discrete_markov`), both kinds'."""
    Ad, Bd = discretize(A, b, T)
    return discrete_markov(Ad, Bd[:, 0], c, length)
