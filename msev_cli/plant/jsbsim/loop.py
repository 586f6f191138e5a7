"""A JSBSim aircraft as a plant kind (``kind: jsbsim``): the true aircraft in the loop of Fig. 1.

The *model* (the ``plant`` section: a JSBSim aircraft and its preset, ``conf/plant/jsbsim.yaml``)
gives the nominal control of eq. (31) (:mod:`~msev_cli.plant.jsbsim.nominal`), the prior ARMAX
model and the linearised time constants (:mod:`~msev_cli.plant.jsbsim.prior`). The *truth* that
the loop flies is the same aircraft with the ``mismatch``: a point mass of (mass_scale − 1) × its
mass, an altitude offset at the start and JSBSim's own fuel burn (the model's fuel is frozen);
or the aircraft that ``truth`` gives (a mapping of plant keys merged over the model's, for
example ``truth={aircraft: c172p}``). ``disturbance`` adds msev's turbulence, written into
JSBSim's ``atmosphere/gust-*`` properties, the same gusts in every case. ``scenario``'s events
change the truth from their samples on (:mod:`~msev_cli.plant.jsbsim.scenario`: the mass, the
CG, the elevator's effectiveness and the thrust, through JSBSim's own properties).

The log has the aircraft's groups (``/nominal``, ``/linearization/time_constant``,
``/prior/theta``, ``/disturbance/gust``), so the report's figures 3–17 are drawn as for the
Aerosonde; the input is the elevator command ``fcs/elevator-cmd-norm`` (units "1"). The model
error's truth is each case's truth, linearised as it flies (:meth:`JSBSimLoopPlant.true_markov`).

Validation (:func:`validate`) loads neither jsbsim, numba nor SciPy; :func:`build` does the work.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

import numpy as np

from ... import state as st
from ...failures import domain_reason
from ...validators import as_mapping
from ..flight import (
    SAMPLE_FLOATS,
    SECTIONS,
    FlightLoopPlant,
    log_groups,
    prepare_stages,
    validate_stages,
)
from ..presets import truth_section
from ..scenario import Schedule
from ..scenario import validate as validate_scenario
from . import scenario as truth_events
from .config import aircraft_file, resolve_preset, validate_mismatch
from .config import validate_plant as _validate_section

__all__ = ["JSBSimLoopPlant", "SAMPLE_FLOATS", "SECTIONS", "build", "default_samples", "from_config", "prediction_cost",
           "trajectory_section", "validate", "validate_plant"]  # fmt: skip


def validate_plant(section, *, T=None, T_key="T", key="plant"):
    """Check a ``kind: jsbsim`` section (:func:`msev_cli.plant.jsbsim.config.validate_plant`)."""
    return _validate_section(section, T=T, T_key=T_key, key=key)


def trajectory_section(cfg):
    """The ``trajectory`` section of a JSBSim run: the preset's, with every non-null key that the
    configuration gives (``trajectory.samples=400``) in its place."""
    _, preset = resolve_preset(as_mapping("plant", cfg.get("plant")))
    base = copy.deepcopy(dict(preset.get("trajectory") or {}))
    given = cfg.get("trajectory")
    if isinstance(given, Mapping):
        base.update({k: v for k, v in given.items() if v is not None})
    return base


def _truth(cfg, plant, T):
    """The validated truth section, or None for the model with the mismatch."""
    truth = cfg.get("truth")
    if truth is None:
        return None
    if isinstance(truth, Mapping):
        merged = {**as_mapping("plant", cfg["plant"]), **dict(truth)}
        merged.setdefault("kind", "jsbsim")
        section = truth_section(merged, plant)
    else:
        section = truth_section(truth, plant)
    return _validate_section(section, T=T, key="truth")


def validate(cfg: Mapping) -> dict:
    """The kind's sections of a composed configuration whose ``T`` is checked, each checked and
    normalised: ``plant``, ``truth``, ``trajectory`` (the preset's), ``nominal`` (bounds: the
    plant's elevator bounds unless given), ``disturbance``, ``mismatch``, ``prior`` and
    ``scenario`` (an event that the truth's aircraft cannot fly refused:
    :func:`~msev_cli.plant.jsbsim.scenario.check_aircraft`)."""
    T = cfg["T"]
    out = {"plant": validate_plant(cfg["plant"], T=T)}
    out["truth"] = _truth(cfg, out["plant"], T)
    nominal = as_mapping("nominal", cfg.get("nominal"))
    if nominal.get("bounds") is None:
        nominal["bounds"] = list(out["plant"]["elevator_bounds"])
    out.update(validate_stages(cfg, trajectory_section(cfg), nominal))
    out["mismatch"] = validate_mismatch(cfg.get("mismatch"))
    out["scenario"] = validate_scenario(cfg.get("scenario"), truth_events.QUANTITIES,
                                        cfg["samples"], T, "jsbsim")  # fmt: skip
    flown = out["truth"] or out["plant"]
    truth_events.check_aircraft(out["scenario"]["events"],
                                aircraft_file(flown["aircraft"], flown["aircraft_dir"]))  # fmt: skip
    return out


#: The cost of the nominal search's prediction (:func:`prediction_cost`): seconds per JSBSim
#: step of 1/120 s (27-40 µs) and per prediction 12 ms more, the fork and what the whole cold
#: search (N = 4, 1200 samples, 2.23 predictions a sample: 55.8 s, docs/benchmarks.md) spends
#: beyond its steps.
PREDICTION_SECONDS = (32e-6, 12e-3)


def prediction_cost(config):
    """``(steps, step_seconds, prediction_seconds)`` of the nominal search's prediction for a
    validated ``config`` (:func:`msev_cli.nominal.settings.search_seconds`): T x ``plant.rate``
    JSBSim steps a sample."""
    return (max(1, round(config["T"] * float(config["plant"]["rate"]))), *PREDICTION_SECONDS)


def default_samples(cfg: Mapping):
    """The trajectory's default length: the preset's ``trajectory.samples`` unless given (a
    preset that does not exist is refused here, naming the plant's key)."""
    return trajectory_section(cfg).get("samples")


def from_config(section, *, T=0.5):
    """A :class:`~msev_cli.plant.jsbsim.fdm.Flight` of a validated section, loaded, untrimmed."""
    from .fdm import Flight

    return Flight(section, T)


def prepare(config, progress=False):
    """Trajectory, nominal control, prior model and linearisation of the model aircraft, and the
    model's trim (which the truth starts from). Returns a dict of them."""
    from ...prior import prior_settings
    from ...trajectory import Trajectory
    from .nominal import load_or_compute_nominal, model_flight
    from .prior import load_or_compute

    T, K, N = config["T"], config["samples"], config["horizon"]
    section, cache_dir = config["plant"], config.get("cache_dir")
    traj = Trajectory.from_config(config["trajectory"])
    model = model_flight(section, traj, T)  # its trim: the truth's start (and a check of it)

    def nominal_of(traj):
        return load_or_compute_nominal(
            section, traj, T, K, N, config["nominal"], cache_dir, progress=progress
        )

    def prior_of(traj, nominal, key):
        return load_or_compute(section, traj, T, nominal, key, config["model"]["order"],
                               prior_settings(config), cache_dir)  # fmt: skip

    ref = prepare_stages(traj, nominal_of, prior_of)
    return {**ref, "trim": model.trim_inputs, "mass": model.mass}


def build(config, progress=False):
    """The :class:`JSBSimLoopPlant` of a validated configuration, with its log groups."""
    from importlib.metadata import version

    from ...disturbances import turbulence_factory
    from .linearize import LINEARIZATION_METHOD

    ref = prepare(config, progress)
    turbulence = turbulence_factory(config["disturbance"], config["T"])
    truth = config.get("truth")
    plant = JSBSimLoopPlant(
        config["plant"] if truth is None else truth, ref, config["T"], config["mismatch"],
        own_mismatch=truth is None, turbulence_factory=turbulence,
    )  # fmt: skip
    plant.events = list(config["scenario"]["events"])
    plant.stride = int(config["plant"]["linearization"]["stride"])
    plant.groups, attrs = log_groups(ref, plant.input_units, config["prior"])
    trim = {f"trim_{k}": float(v) for k, v in ref["trim"].items() if not isinstance(v, dict)}
    plant.attrs = {
        **attrs,
        "linearization": {
            "stride": int(config["plant"]["linearization"]["stride"]),
            "method": LINEARIZATION_METHOD,
        },  # fmt: skip
        "jsbsim": {
            "aircraft": config["plant"]["aircraft"],
            "preset": config["plant"]["preset"],
            "version": version("jsbsim"),
            "model_mass_kg": float(ref["mass"]),
            "truth_point_mass_kg": float(plant.point_mass),
            **trim,
        },  # fmt: skip
    }
    return plant


class JSBSimLoopPlant(FlightLoopPlant):
    """The true JSBSim aircraft in the loop of Fig. 1, tracking the nominal trajectory
    (:class:`~msev_cli.plant.flight.FlightLoopPlant`).

    The input deviation is the elevator command's: δE(k) = δE_nom(k) + Δu(k), clipped to
    ``plant.elevator_bounds``; msev's inner loops hold the wings level and the airspeed. The
    elevator's actuator is the aircraft's own FCS (``plant.actuator: aircraft``). Each case
    flies a fresh truth, started from the model's trim, whose copy has the edits of the
    scenario's quantities; the events act on it from their samples
    (:class:`~msev_cli.plant.jsbsim.scenario.TruthEvents`).
    """

    kind = "jsbsim"
    input_units = "1"
    units = {**FlightLoopPlant.units, "throttle": "1", "mass": "kg", "delta_cmd": "input",
             "delta_applied": "rad"}  # fmt: skip
    scenario_columns = truth_events.COLUMNS
    scenario_units = truth_events.UNITS

    #: The elevator's deflection that the log records as applied (``delta_applied``): the
    #: surface angle that the aircraft's FCS and its actuator give.
    SURFACE = "fcs/elevator-pos-rad"

    def __init__(self, section, ref, T, mismatch, *, own_mismatch=True, turbulence_factory=None):
        super().__init__(ref["nominal"], ref["theta_prior"], turbulence_factory)
        self.section, self.ref, self.T, self.mismatch = section, ref, float(T), mismatch
        self.point_mass = (mismatch["mass_scale"] - 1.0) * ref["mass"] if own_mismatch else 0.0
        self.bounds = tuple(section["elevator_bounds"])
        #: the scenario's events (validated), applied to the truth of each case
        self.events = []
        #: the samples between two linearisations of the truth (:meth:`true_markov`; None: none)
        self.stride = None
        self._linearizations = None

    def _truth(self):
        """A fresh truth: trimmed by JSBSim at its own mass (the point mass on), altitude0 +
        altitude_offset, then flying the model's trimmed commands, so that it starts near its
        equilibrium (engine, actuators) and deviates through the mismatch only."""
        from .fdm import Flight

        quantities = {name for event in self.events for name in event if name != "t"}
        flight = Flight(self.section, self.T, quantities)
        flight.x_origin = self.ref["trajectory"].x0
        if self.point_mass:
            flight.set_point_mass(self.point_mass, self.mismatch["point_mass_offset"])
        traj = self.ref["trajectory"]
        flight.trim(traj.airspeed, traj.altitude0 + self.mismatch["altitude_offset"])
        flight.use_commands(self.ref["trim"])
        flight.freeze_fuel(not self.mismatch["fuel_burn"])
        return flight

    def start(self, samples, streams):
        K = samples
        self.flight = self._truth()
        self.allocate(K, streams)
        self._x[0] = self.flight.state()
        self._throttle = np.full(K, np.nan)
        self._delta_cmd = np.full(K, np.nan)
        self._delta_applied = np.full(K, np.nan)
        self._mass = np.full(K + 1, np.nan)
        self._mass[0] = self.flight.mass
        self._schedule = Schedule(self.events, self.T)
        self._truth_events = truth_events.TruthEvents(self.flight)
        self._discard_linearizations()
        if self.stride is not None and self.model_kept:
            from .reference import TruthLinearizations, linearization_points

            points = linearization_points(K, self.stride, self.events, self.T)
            self._linearizations = TruthLinearizations(points)

    def _discard_linearizations(self):
        """Collect and forget the last case's linearisations of the truth, if any."""
        if self._linearizations is not None:
            self._linearizations.discard()
            self._linearizations = None

    def apply(self, k, du):
        flight = self.flight
        lo, hi = self.bounds
        de_nom = float(self.nominal.u[k, st.DE])
        de = de_nom + du
        self._saturated[k] = de <= lo or de >= hi
        de = min(max(de, lo), hi)
        if self._linearizations is not None:
            self._linearizations.start(k, flight, de)
        due = self._schedule.due(k)
        if due:
            self._truth_events.act(due)
        if self._turb is not None:
            self._gust[k] = self._turb.step(flight.airspeed(), float(-self._x[k, st.Z]))
            flight.set_gust(self._gust[k])
        if self.point_mass and self.mismatch["mass_rate"]:
            flight.set_point_mass_weight(self.point_mass + self.mismatch["mass_rate"] * k * self.T)
        flight.set_elevator(de)
        code, surface = flight.advance_mean(self.SURFACE)
        u, throttle = flight.inputs()
        self._u[k], self._throttle[k] = u, throttle
        if code:
            raise self.domain_failure(k, code)
        self._delta_cmd[k], self._delta_applied[k] = de_nom + du, surface
        self._x[k + 1] = flight.state()
        self._mass[k + 1] = flight.mass
        return de - de_nom

    def true_markov(self, samples, length):
        """The truth of the model error: the Markov parameters from the elevator command to Z of
        the case's truth, linearised in the loop every :attr:`stride` samples and after each
        event, each held until the next (:mod:`~msev_cli.plant.jsbsim.reference`); None
        without a stride."""
        if self._linearizations is None:
            return None
        return self._linearizations.markov(samples, self.T, length)

    def finish_run(self, cases):
        """The flight's run-level datasets (:meth:`FlightLoopPlant.finish_run`), once the last
        case's linearisations are collected."""
        self._discard_linearizations()
        super().finish_run(cases)

    def domain_failure(self, k, code):
        """The :class:`~msev_cli.errors.SimulationFailure` of sample k, during which the true
        aircraft left ``plant.domain`` with the :meth:`~msev_cli.plant.jsbsim.fdm.Flight.domain_error`
        ``code`` (the step recorded is k: JSBSim's state after it is not kept)."""
        from ...errors import SimulationFailure
        from .fdm import DOMAIN_REASONS

        reason = domain_reason(DOMAIN_REASONS, code)
        return SimulationFailure(k, f"the true {self.section['aircraft']}: {reason}")

    def extra_arrays(self):
        """The throttle and the mass, and the elevator: ``delta_cmd``, the command
        δE_nom(k) + Δu(k) before ``plant.elevator_bounds`` (elevator-cmd-norm); ``delta_applied``,
        the surface's mean deflection over the sample [rad] (:attr:`SURFACE`)."""
        return {"throttle": self._throttle, "mass": self._mass, "delta_cmd": self._delta_cmd,
                "delta_applied": self._delta_applied}  # fmt: skip
