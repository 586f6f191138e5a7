"""The aircraft as a plant kind (``kind: aircraft``): the true aircraft in the loop of Fig. 1.

The *model* aircraft (the ``plant`` section) and the ``trajectory`` give the nominal control of
eq. (31) (``nominal``), the prior ARMAX model and the linearised time constants (``prior``). The
*true* aircraft that the loop flies is the model with the ``mismatch`` applied, or the aircraft
that ``truth`` names. ``disturbance`` adds turbulence. Everything that only the aircraft needs
(the gust group, ``z_meas``, the time-constant agreement, the nominal and prior groups of the log)
comes from here, through the protocol of :mod:`msev_cli.plant.loop`.

Validation (:func:`validate`) loads neither numba nor SciPy; :func:`build` does the work.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping

import numpy as np

from ... import state as st
from ...errors import SimulationFailure
from ...model_error import MARKOV_SAMPLES
from ...validators import as_float, as_mapping
from ..flight import SAMPLE_FLOATS as FLIGHT_FLOATS
from ..flight import (
    SECTIONS,
    FlightLoopPlant,
    log_groups,
    prepare_stages,
    validate_stages,
)
from ..flight import default_samples as _default_samples
from ..presets import truth_section
from ..scenario import Schedule
from ..scenario import validate as validate_scenario
from . import scenario as truth_events
from .config import validate_aircraft

__all__ = [
    "AircraftLoopPlant",
    "SAMPLE_FLOATS",
    "SECTIONS",
    "actuator_attrs",
    "actuator_vector",
    "build",
    "default_samples",
    "from_config",
    "prediction_cost",
    "prepare",
    "true_aircraft_section",
    "validate",
    "validate_plant",
]


#: float64 values per sample (:data:`msev_cli.plant.flight.SAMPLE_FLOATS`), and the model error:
#: per case its series, per run the truth's M Markov parameters (:meth:`AircraftLoopPlant.true_markov`).
SAMPLE_FLOATS = (FLIGHT_FLOATS[0] + 1, FLIGHT_FLOATS[1] + MARKOV_SAMPLES)


def validate_plant(section, *, T=None, T_key="T"):
    """Check an aircraft plant section (see :func:`msev_cli.plant.aircraft.config.validate_aircraft`)
    and return it as a plain dict."""
    return validate_aircraft(section, T=T, T_key=T_key)


def validate(cfg: Mapping) -> dict:
    """The kind's sections of a composed configuration whose ``T`` is already checked, each
    checked and normalised: ``plant``, ``truth``, ``trajectory``, ``nominal``, ``disturbance``,
    ``mismatch`` and ``prior``."""
    T = cfg["T"]
    out = {"plant": validate_plant(cfg["plant"], T=T)}
    truth = truth_section(cfg.get("truth"), out["plant"])
    out["truth"] = None if truth is None else validate_aircraft(truth, T=T, key="truth")
    out.update(validate_stages(cfg, as_mapping("trajectory", cfg.get("trajectory")),
                               as_mapping("nominal", cfg.get("nominal"))))  # fmt: skip
    mismatch = as_mapping("mismatch", cfg.get("mismatch"))
    mismatch["mass_scale"] = as_float(
        "mismatch.mass_scale", mismatch.get("mass_scale"), low=0.0, low_open=True
    )
    mismatch["mass_rate"] = as_float("mismatch.mass_rate", mismatch.get("mass_rate"))
    mismatch["altitude_offset"] = as_float(
        "mismatch.altitude_offset", mismatch.get("altitude_offset")
    )
    out["mismatch"] = mismatch
    out["scenario"] = validate_scenario(cfg.get("scenario"), truth_events.QUANTITIES, cfg["samples"], T,
                                        "aircraft")  # fmt: skip
    return out


#: The cost of the nominal search's prediction (:func:`prediction_cost`): seconds per DOP853
#: step (43-65 µs for the 5 steps of a 0.5 s sample, about 9 µs a step, measured at N = 4 to 400
#: on the 2-core development machine; the default search estimated at 1.35 s against 1.43-1.60
#: s measured, docs/benchmarks.md) and none per prediction beyond its steps.
PREDICTION_SECONDS = (9e-6, 0.0)


def prediction_cost(config):
    """``(steps, step_seconds, prediction_seconds)`` of the nominal search's prediction for a
    validated ``config`` (:func:`msev_cli.nominal.settings.search_seconds`): ``nominal.n_sub``
    steps a sample, or ceil(T / ``plant.dt_sub``)."""
    n_sub = config["nominal"].get("n_sub")
    steps = (
        int(n_sub) if n_sub else max(1, math.ceil(config["T"] / config["plant"]["dt_sub"] - 1e-9))
    )
    return (steps, *PREDICTION_SECONDS)


def default_samples(cfg: Mapping):
    """The trajectory's default length, ``trajectory.samples``."""
    return _default_samples(cfg.get("trajectory"))


def from_config(section, *, T=0.5):
    """The :class:`~msev_cli.plant.aircraft.model.Aircraft` of a validated section."""
    from .model import Aircraft

    return Aircraft.from_config(section, T=T)


def true_aircraft_section(plant, mismatch):
    """The ``plant`` section of the true aircraft: the model's, with the configured mismatch.

    ``mismatch.mass_scale`` multiplies the mass and every inertia; ``mismatch.mass_rate`` [kg/s]
    replaces the model's mass rate (the non-stationarity of the true aircraft).
    """
    section = copy.deepcopy(dict(plant))
    scale = float(mismatch.get("mass_scale", 1.0))
    section["mass"] = float(section["mass"]) * scale
    section["inertia"] = {k: float(v) * scale for k, v in section["inertia"].items()}
    section["mass_rate"] = float(mismatch.get("mass_rate", section.get("mass_rate", 0.0)))
    return section


#: What :func:`prepare` prepared in this process, by the content of the sections it reads: a
#: Monte Carlo worker prepares its experiment once for all its seeds.
_PREPARED: dict = {}

#: The sections and keys of a configuration that what :func:`prepare` returns depends on.
PREPARED_FROM = ("plant", "truth", "mismatch", "trajectory", "nominal", "prior", "T", "samples",
                 "horizon", "cache_dir")  # fmt: skip


def prepare(config, progress=False):
    """Model and true aircraft, trajectory, nominal control, prior model and linearisation.

    Returns a dict with ``model``, ``true``, ``trajectory``, ``nominal``, ``nominal_hit``,
    ``theta_prior``, ``time_constant`` (linearised), ``prior_hit``, and ``open_loop_steps``, the
    memory of the integrated steps that :class:`AircraftLoopPlant` reuses. What it returns is
    kept for the process (keyed by the content of :data:`PREPARED_FROM`, ``model.order`` and
    ``model.integral``), and returned again for the same configuration; nothing in it is changed
    by a run.
    """
    from ...cache import content_key

    model = config["model"]
    key = content_key([config.get(k) for k in PREPARED_FROM]
                      + [model["order"], model.get("integral", "none")])  # fmt: skip
    if key not in _PREPARED:
        if len(_PREPARED) >= 4:
            _PREPARED.clear()
        _PREPARED[key] = _prepare(config, progress)
    return _PREPARED[key]


def _prepare(config, progress):
    from ... import prior
    from ...trajectory import Trajectory
    from .nominal import cache_key, load_or_compute_nominal

    T, K, N = config["T"], config["samples"], config["horizon"]
    model = from_config(config["plant"], T=T)
    truth = config.get("truth")
    if truth is None:
        truth = true_aircraft_section(config["plant"], config["mismatch"])
    true = from_config(truth, T=T)
    cache_dir = config.get("cache_dir")

    def nominal_of(traj):
        nominal, hit = load_or_compute_nominal(
            model, traj, T, K, N, config["nominal"], cache_dir, progress=progress
        )
        return nominal, hit, cache_key(model, traj, T, K, N, config["nominal"])

    def prior_of(traj, nominal, key):
        theta, tau, hit = prior.load_or_compute(
            model,
            nominal,
            key,
            T,
            config["model"]["order"],
            prior.prior_settings(config),
            cache_dir,
        )
        return theta, tau, None, hit

    return {
        **prepare_stages(Trajectory.from_config(config["trajectory"]), nominal_of, prior_of),
        "model": model,
        "true": true,
        # the steps AircraftLoopPlant remembers: x(k), u(k), x(k + 1) per step, and which are known
        "open_loop_steps": _step_memory(K),
    }


def build(config, progress=False):
    """The :class:`AircraftLoopPlant` of a validated configuration, with its log groups."""
    from ...disturbances import turbulence_factory

    ref = prepare(config, progress)
    turbulence = turbulence_factory(config["disturbance"], config["T"])
    plant = AircraftLoopPlant(
        ref["true"], ref["nominal"], config["T"], config["mismatch"]["altitude_offset"], turbulence
    )
    plant.theta_prior = ref["theta_prior"]
    plant.step_memory = ref["open_loop_steps"]
    plant.groups, plant.attrs = log_groups(ref, plant.input_units, config["prior"])
    plant.attrs["actuator"] = actuator_attrs(plant.actuator)
    plant.events = list((config.get("scenario") or {}).get("events") or [])
    plant.cache_dir = config.get("cache_dir")
    return plant


def actuator_attrs(vector):
    """The ``/actuator`` attributes of the log for an :func:`actuator_vector`: ``kind`` and, for a
    servo, ``rate_limit`` [rad/s] (inf: none) and ``time_constant`` [s], the values flown."""
    if not vector[0]:
        return {"kind": "ideal"}
    return {"kind": "servo", "rate_limit": float(vector[1]), "time_constant": float(vector[2])}


def _step_memory(K):
    """An empty memory of K steps for :func:`~msev_cli.plant.aircraft.loop_kernels.loop_step`:
    x(k), u(k), the elevator's deflection δ(k) and x(k + 1) per step, and which are known."""
    return np.zeros((K, 2 * st.N_STATES + st.N_INPUTS + 1)), np.zeros(K, dtype=bool)


def actuator_vector(section):
    """The actuator of an aircraft section as :func:`~msev_cli.plant.aircraft.loop_kernels.loop_step`
    reads it: ``[1 for a servo (0: ideal), rate limit (inf: none), time constant]``."""
    from .actuator import resolve_actuator

    actuator = resolve_actuator(section.get("actuator"))
    if actuator["kind"] == "ideal":
        return np.array([0.0, np.inf, 0.0])
    rate = actuator["rate_limit"]
    return np.array([1.0, np.inf if rate is None else rate, actuator["time_constant"]])


class AircraftLoopPlant(FlightLoopPlant):
    """The true aircraft in the loop of Fig. 1, tracking the nominal trajectory
    (:class:`~msev_cli.plant.flight.FlightLoopPlant`).

    The input deviation is the elevator correction: δE(k) = δE_nom(k) + Δu(k), saturated at the
    airframe's bound, with δA and δR left to the inner lateral loop. The elevator's actuator is
    the true aircraft's ``actuator`` (:mod:`msev_cli.plant.aircraft.actuator`): ideal, the
    surface at the saturated command at once; or a servo, which follows it with its lag and rate
    limit from where the surface was, starting at rest at the first nominal command. Gusts from
    ``turbulence_factory`` (a callable taking the ``turbulence`` random stream) are held over
    each sample and enter through the air-relative velocity.
    """

    kind = "aircraft"
    input_units = "rad"
    units = {**FlightLoopPlant.units, "delta_cmd": "input", "delta_applied": "input",
             "rate_limited": "1"}  # fmt: skip
    scenario_columns = truth_events.COLUMNS
    scenario_units = truth_events.UNITS

    def __init__(self, aircraft, nominal, T, altitude_offset=0.0, turbulence_factory=None):
        super().__init__(nominal, None, turbulence_factory)
        self.aircraft, self.T = aircraft, float(T)
        self.altitude_offset = float(altitude_offset)
        #: (memory, known) of :func:`~msev_cli.plant.aircraft.loop_kernels.loop_step`: the calm,
        #: uncorrected steps, the open loop's flight, the same for every seed, integrated once
        #: per process
        self.step_memory = None
        self._failed = np.empty(st.N_STATES)
        #: the true aircraft's actuator (:func:`actuator_vector`)
        self.actuator = actuator_vector(aircraft.config)
        #: the scenario's events (validated), applied to the true aircraft of each case
        self.events = []
        #: where the truth's linearisation is kept (:meth:`true_markov`; None: not kept)
        self.cache_dir = None

    def start(self, samples, streams):
        K = samples
        self.allocate(K, streams)
        self._x[0] = self.nominal.x[0]
        self._x[0, st.Z] -= self.altitude_offset
        from . import loop_kernels  # compiled: loaded when a case starts, not to validate

        self._kernels = loop_kernels
        # the memory holds calm steps only: a run with gusts neither reads nor fills it
        calm = self._turb is None
        remember = calm and self.step_memory is not None and len(self.step_memory[1]) >= K
        memory, known = self.step_memory if remember else _step_memory(K)
        table = loop_kernels.calm_table() if calm else self._turb.compiled_table(K)
        # the servo starts at rest at the first nominal command, the trimmed elevator
        delta = np.full(K + 1, np.nan)
        sat = self.aircraft.saturation
        delta[0] = min(max(float(self.nominal.u[0, st.DE]), -sat), sat)
        self._args = loop_kernels.PlantArgs(
            x=self._x, u=self._u, nominal_u=self.nominal.u, saturated=self._saturated,
            params=self.aircraft.params, wind=np.zeros(3), T=self.T,
            n_sub=self.aircraft.n_substeps(self.T), remember=remember, memory=memory,
            known=known, failed=self._failed, actuator=self.actuator, delta=delta,
            delta_cmd=np.full(K, np.nan), delta_applied=np.full(K, np.nan),
            limited=np.zeros(K, dtype=bool), z_ref=self._z_ref, turbulent=not calm,
            gust=self._gust, table=table, gusts=np.zeros(1, dtype=np.int64),
            event_at=np.array([-1], dtype=np.int64),
        )  # fmt: skip
        # the scenario's events: the compiled sample stops at each, for compiled_resolve
        self._schedule = Schedule(self.events, self.T)
        self._values = dict(truth_events.INITIAL)
        self._args.event_at[0] = self._schedule.first()

    def apply(self, k, du):
        # the gust of the sample, then the sample; an uncorrected step in calm air is
        # remembered (the open loop: the same for every seed)
        code, u_dev, _ = self._kernels.loop_apply(self._args, k, du)
        while code == self._kernels.NEEDS_PYTHON:
            self.compiled_resolve(k)
            code, u_dev, _ = self._kernels.loop_apply(self._args, k, du)
        if code:
            raise self.domain_failure(k, code)
        return u_dev

    def true_markov(self, samples, length):
        """The truth of the model error: the Markov parameters from the elevator command to Z
        of the true aircraft in force at each step (the scenario's events applied), linearised
        at the nominal point and held over T
        (:func:`~msev_cli.plant.aircraft.reference.load_or_compute`)."""
        from .reference import load_or_compute

        return load_or_compute(self.aircraft, self.nominal, self.T, samples, self.events,
                               self.actuator, length, self.cache_dir)  # fmt: skip

    def input_limited(self, k):
        """Whether the servo's rate limit acted during sample k (after :meth:`apply`)."""
        return bool(self._args.limited[k])

    def extra_arrays(self):
        """The elevator's actuator per sample: ``delta_cmd``, the command δ_c(k) before the
        bound; ``delta_applied``, the surface's mean deflection over the sample (ideal: the
        saturated command); ``rate_limited``, 1 where the servo's rate limit acted."""
        args = self._args
        return {"delta_cmd": args.delta_cmd, "delta_applied": args.delta_applied,
                "rate_limited": args.limited.astype(np.float64)}  # fmt: skip

    def compiled_resolve(self, k):
        """What sample k needs from Python before it can be done (again): the scenario's events
        that act from k (:meth:`apply_events`), or else what its gust needs, the checks, the note
        and the discretisation of the turbulence
        (:meth:`~msev_cli.disturbances.generator.Turbulence.resolve`, which raises the case's
        :class:`~msev_cli.errors.SimulationFailure`); the bundle then holds the new table."""
        if k == self._args.event_at[0]:
            self.apply_events(k)
            return
        V, h = self._kernels.sample_air(self._args, k)
        self._turb.resolve(V, h, k)
        self._args = self._args._replace(table=self._turb.table)

    def apply_events(self, k):
        """The scenario's events that act from sample k, on the true aircraft of the case: its
        parameter vector in the bundle from the quantities' new values
        (:func:`~msev_cli.plant.aircraft.scenario.event_params`, on the vector of the aircraft
        as the run started, which stays as it is for the model and the next case). The memory
        of the open loop's steps is neither read nor written from k on: it holds the aircraft
        without events."""
        for event in self._schedule.due(k):
            self._values = truth_events.updated(self._values, event, k * self.T)
        params = truth_events.event_params(self.aircraft.params, self._values)
        known = np.zeros(len(self._args.known), dtype=bool)
        self._args = self._args._replace(params=params, remember=False, known=known)
        self._args.event_at[0] = self._schedule.after(k)

    def arrays(self):
        if self._turb is not None and self._turb.table is not None:
            # the generator as the gusts generated leave it (its random stream, its count)
            self._turb.compiled_finish(int(self._args.gusts[0]))
        return super().arrays()

    def domain_failure(self, k, code):
        """The :class:`~msev_cli.errors.SimulationFailure` of sample k, whose end state (step
        k + 1) left the domain with the :func:`~msev_cli.plant.aircraft.integrate.domain_error`
        ``code``: its reason with the configured limit and the state's value
        (:meth:`~msev_cli.plant.aircraft.model.Aircraft.domain_reason`)."""
        return SimulationFailure(k + 1, self.aircraft.domain_reason(code, self._failed))

    def compiled_args(self):
        """The plant's arguments of :func:`msev_cli.compiled_loop.run_steps` for the case
        started: its :class:`~msev_cli.plant.aircraft.loop_kernels.PlantArgs`, the plant's own
        state, in calm air and in turbulence."""
        return self._args
