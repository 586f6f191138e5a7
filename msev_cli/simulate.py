"""The closed loop of Fig. 1, run for every case on the same random numbers.

:func:`run` takes a validated configuration (a plain dict, see :func:`msev_cli.config.validate`)
and returns a :class:`RunResult`; :func:`execute` also writes the log and never raises on a
numerical failure. Neither touches Hydra.
"""

from __future__ import annotations

import copy
import traceback
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from . import log as runlog
from .controllers import make_controller
from .errors import SimulationFailure
from .metrics import case_metrics, time_constant_agreement
from .plant.time_constants import armax_time_constant


def stream(seed, purpose):
    """The random stream of one purpose ("measurement", "plant", "excitation", "turbulence", ...).

    Each purpose has its own :class:`numpy.random.Generator`, derived from the run's seed and a
    stable hash of the purpose's name, so that adding a stream never changes the others, and
    every case of a run draws the same numbers.
    """
    key = zlib.crc32(purpose.encode())
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(key,))))


@dataclass
class CaseResult:
    """The record of one case: per-step arrays, safeguard counts and status."""

    name: str
    arrays: dict
    events: dict
    status: str = "complete"
    failed_step: int = -1
    reason: str = ""
    metrics: dict = field(default_factory=dict)


def run_case(
    plant,
    controller,
    samples,
    streams,
    noise_var,
    du_max=None,
    excitation_std=0.0,
    max_error=None,
    T=1.0,
    progress=False,
):
    """Run one case of the loop of Fig. 1 for ``samples`` steps.

    At step k: y(k) = plant output deviation + measurement noise; the controller asks for Δu(k);
    Δu is bounded by ``du_max``; the excitation is added; the plant applies it (saturating) and
    returns the deviation actually applied, which the controller records.

    A :class:`~msev_cli.errors.SimulationFailure` (raised by the plant, e.g. a stall), an output
    error beyond ``max_error``, a NaN or a singular matrix stops the case; its arrays keep NaN
    from that step on and the status, step and reason are recorded.
    """
    K, n = samples, controller.order
    plant.start(K, streams)
    e_m = np.sqrt(noise_var) * streams("measurement").standard_normal(K)
    excitation = excitation_std * streams("excitation").standard_normal(K)
    arr = {
        "y": np.full(K, np.nan),
        "u_dev": np.full(K, np.nan),
        "du": np.full(K, np.nan),
        "tracking_error": np.full(K, np.nan),
        "eps": np.full(K, np.nan),
        "theta": np.full((K, 3 * n), np.nan),
        "gain": np.full((K, n), np.nan),
        "xhat": np.full((K, n), np.nan),
    }
    clips = 0
    status, failed_step, reason = "complete", -1, ""
    for k in tqdm(range(K), desc=controller.name, disable=not progress, leave=False):
        try:
            y_true = plant.output(k)
            if not np.isfinite(y_true):
                raise SimulationFailure(k, "non-finite plant output")
            if max_error is not None and abs(y_true) > max_error:
                raise SimulationFailure(
                    k, f"|tracking error| {abs(y_true):.4g} exceeds max_error {max_error:g}"
                )
            y = y_true + e_m[k]
            du = controller.control(y)
            if not np.isfinite(du):
                raise SimulationFailure(k, "non-finite control correction")
            if du_max is not None and abs(du) > du_max:
                du = float(np.clip(du, -du_max, du_max))
                clips += 1
            u = plant.apply(k, du + excitation[k])
            controller.commit(u)
        except SimulationFailure as exc:
            status, failed_step, reason = "failed", exc.step, exc.reason
            break
        except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
            status, failed_step, reason = "failed", k, f"{type(exc).__name__}: {exc}"
            break
        diag = controller.diagnostics()
        arr["y"][k], arr["u_dev"][k], arr["du"][k], arr["tracking_error"][k] = y, u, du, y_true
        for key in ("eps", "theta", "gain", "xhat"):
            arr[key][k] = diag[key]
    arr.update(plant.arrays())
    arr["time_constant"] = armax_time_constant(arr["theta"][:, :n], T)
    events = {**controller.events(), "du_clips": clips}
    result = CaseResult(controller.name, arr, events, status, failed_step, reason)
    result.metrics = case_metrics(arr["tracking_error"], arr["du"], arr.get("saturated", None))
    return result


@dataclass
class RunResult:
    """Everything one run produces, ready for :func:`msev_cli.log.write_log`."""

    config: dict
    time: np.ndarray
    cases: list
    groups: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    @property
    def status(self):
        return "complete" if all(c.status == "complete" for c in self.cases) else "failed"


class AircraftLoopPlant:
    """The true aircraft in the loop of Fig. 1, tracking the nominal trajectory.

    The output is the altitude deviation y(k) = Z(k) − Z_ref(k), where Z_ref is the nominal
    trajectory ``nominal.x[:, Z]`` that the nominal control produces on the model; the input
    deviation is the elevator correction: δE(k) = δE_nom(k) + Δu(k), saturated at the airframe's
    bound, with δA and δR left to the inner lateral loop. Gusts from ``turbulence`` are held over
    each sample and enter through the air-relative velocity.
    """

    kind = "aircraft"
    output_units = "m"
    input_units = "rad"

    def __init__(self, aircraft, nominal, T, altitude_offset=0.0, turbulence_factory=None):
        self.aircraft, self.nominal, self.T = aircraft, nominal, float(T)
        self.altitude_offset = float(altitude_offset)
        self.turbulence_factory = turbulence_factory

    def start(self, samples, streams):
        from .plant import state as st

        K = samples
        self._st = st
        self._x = np.full((K + 1, st.N_STATES), np.nan)
        self._x[0] = self.nominal.x[0]
        self._x[0, st.Z] -= self.altitude_offset
        self._u = np.full((K, st.N_INPUTS), np.nan)
        self._gust = np.zeros((K, 3))
        self._saturated = np.zeros(K, dtype=bool)
        self._z_ref = self.nominal.x[: K + 1, st.Z]
        self._turb = None
        if self.turbulence_factory is not None:
            self._turb = self.turbulence_factory(streams("turbulence"))

    def output(self, k):
        return float(self._x[k, self._st.Z] - self._z_ref[k])

    def apply(self, k, du):
        st, x = self._st, self._x[k]
        u = self.nominal.u[k].copy()
        limit = self.aircraft.saturation
        de = u[st.DE] + du
        self._saturated[k] = abs(de) >= limit
        u[st.DE] = min(max(de, -limit), limit)
        if self._turb is not None:
            # the filters are scaled with the airspeed: body velocity relative to the last gust
            air = x[:3] - (self._gust[k - 1] if k else 0.0)
            self._gust[k] = self._turb.step(float(np.linalg.norm(air)), float(-x[st.Z]))
        self._x[k + 1] = self.aircraft.step(x, u, self.T, t=k * self.T, wind=self._gust[k])
        self._u[k] = u
        return float(u[st.DE] - self.nominal.u[k, st.DE])

    def arrays(self):
        K = len(self._u)
        return {
            "x": self._x,
            "u": self._u,
            "saturated": self._saturated.astype(np.float64),
            "z_ref": self._z_ref[:K],
            "gust": self._gust,
        }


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


def prepare_aircraft(config, progress=False):
    """Model and true aircraft, trajectory, nominal control, prior model and linearisation.

    Returns a dict with ``model``, ``true``, ``trajectory``, ``nominal``, ``nominal_hit``,
    ``theta_prior``, ``time_constant`` (linearised), ``prior_hit``.
    """
    from . import nominal as nominal_mod
    from . import prior
    from .plant import Aircraft
    from .trajectory import Trajectory

    T, K, N = config["T"], config["samples"], config["horizon"]
    model = Aircraft.from_config(config["plant"], T=T)
    true = Aircraft.from_config(true_aircraft_section(config["plant"], config["mismatch"]), T=T)
    traj = Trajectory.from_config(config["trajectory"])
    cache_dir = config.get("cache_dir")
    nominal, hit = nominal_mod.load_or_compute_nominal(
        model, traj, T, K, N, config["nominal"], cache_dir, progress=progress
    )
    if nominal.status == "failed":
        raise SimulationFailure(nominal.failure_step or 0, f"nominal control: {nominal.failure}")
    key = nominal_mod.cache_key(model, traj, T, K, N, config["nominal"])
    theta, tau, prior_hit = prior.load_or_compute(
        model, nominal, key, T, config["model"]["order"], dict(config["prior"]), cache_dir
    )
    return {
        "model": model,
        "true": true,
        "trajectory": traj,
        "nominal": nominal,
        "nominal_hit": hit,
        "theta_prior": theta,
        "time_constant": tau,
        "prior_hit": prior_hit,
    }


def _make_plant(config, progress=False):
    """The loop plant of a validated config, the prior model of each case, and the extra log
    groups and attributes that belong to the plant.

    Returns ``(plant, priors, groups, attrs)``; ``priors`` maps a case to the Θ it starts from
    (or holds), and a case that is not in it starts from ``model.theta0``. On the known ARMAX
    plant only ``fixed`` has one, the true parameters; on the aircraft every case starts from
    the prior model identified offline.
    """
    section = config["plant"]
    if section["kind"] == "armax":
        from .plant.armax import ArmaxPlant

        plant = ArmaxPlant.from_config(section)
        return plant, {"fixed": plant.true_theta(config["model"]["order"])}, {}, {}
    from .disturbances import make_turbulence

    ref = prepare_aircraft(config, progress)
    disturbance = config.get("disturbance")

    def turbulence(rng):
        return make_turbulence(disturbance, config["T"], rng)

    nominal = ref["nominal"]
    plant = AircraftLoopPlant(
        ref["true"], nominal, config["T"], config["mismatch"]["altitude_offset"], turbulence
    )
    groups = {
        "nominal/x": (nominal.x, "SI (state order of eq. 29)"),
        "nominal/u": (nominal.u, "rad"),
        "nominal/z_desired": (nominal.z_desired, "m"),
        "nominal/deflection": (nominal.deflection, "m"),
        "nominal/evaluations": nominal.evaluations,
        "nominal/domain_limited": np.asarray(nominal.domain_limited, dtype=np.float64),
        "linearization/time_constant": (ref["time_constant"], "s"),
        "prior/theta": (ref["theta_prior"], "1"),
    }
    attrs = {
        "nominal": {**nominal.attrs(), "cache_hit": bool(ref["nominal_hit"])},
        "prior": {"cache_hit": bool(ref["prior_hit"]), **config["prior"]},
    }
    return plant, dict.fromkeys(config["cases"], ref["theta_prior"]), groups, attrs


def run(config, progress=False):
    """Simulate every case of a validated configuration on common random numbers."""
    K, seed = config["samples"], config["seed"]
    plant, priors, groups, extra = _make_plant(config, progress)
    cases = []
    for case in config["cases"]:
        prior = priors.get(case)
        controller = make_controller(case, config["model"], config["controller"], prior)
        cases.append(
            run_case(
                plant,
                controller,
                K,
                lambda purpose: stream(seed, purpose),
                config["noise"]["var"],
                du_max=config["controller"]["du_max"],
                excitation_std=config["plant"].get("excitation_std", 0.0),
                max_error=config["max_error"],
                T=config["T"],
                progress=progress,
            )
        )
    out = plant.output_units
    units = {"y": out, "tracking_error": out, "z_meas": out, "z_ref": out, "eps": out}
    units.update(u=plant.input_units, u_dev=plant.input_units, du=plant.input_units)
    units.update(time_constant="s", gust="m/s", x="SI (state order of eq. 29)", saturated="1")
    if plant.kind == "aircraft":
        gust = cases[0].arrays.get("gust") if cases else None
        if config["disturbance"].get("kind", "none") != "none" and gust is not None:
            groups["disturbance/gust"] = (gust, "m/s")
        tau_lin = groups["linearization/time_constant"][0][:K]
        for case in cases:
            case.arrays.pop("gust", None)
            case.arrays["z_meas"] = case.arrays["y"] + case.arrays["z_ref"]
            case.metrics["time_constant_agreement"] = time_constant_agreement(
                case.arrays["time_constant"], tau_lin
            )
    time = np.arange(K) * config["T"]
    return RunResult(config, time, cases, groups=groups, units=units, extra=extra)


CASE_UNITS = {"eps": None, "theta": "1", "gain": None, "xhat": None}


def log_contents(result: RunResult):
    """Datasets and group attributes of the log of ``result`` (see docs/log-format.md)."""
    data = {"time": (result.time, "s")}
    gattrs = {"cases": {"order": [c.name for c in result.cases]}, "metrics": {}}
    for case in result.cases:
        for key, value in case.arrays.items():
            units = result.units.get(key, CASE_UNITS.get(key))
            data[f"cases/{case.name}/{key}"] = value if units is None else (value, units)
        for key, value in case.metrics.items():
            data[f"metrics/{case.name}/{key}"] = np.float64(value)
        gattrs[f"cases/{case.name}"] = {
            "status": case.status,
            "failed_step": case.failed_step,
            "reason": case.reason,
            **{f"events_{k}": int(v) for k, v in case.events.items()},
        }
    for path, value in result.groups.items():
        data[path] = value
    gattrs.update(result.extra)
    return data, gattrs


def execute(config, out_dir, progress=False, overrides=()):
    """Run a validated configuration and write ``out_dir/log.h5``; return (path, status, error).

    ``overrides`` (the job's command-line overrides) are stored as the root attribute
    ``overrides`` so that a sweep report can tabulate jobs by them.

    Any exception during the run is caught and written into a failed log with its message, so
    that nothing is lost and a sweep can go on.
    """
    path = Path(out_dir) / runlog.LOG_NAME
    try:
        result = run(config, progress=progress)
    except Exception as exc:  # noqa: BLE001 - every failure is recorded, none is fatal
        error = f"{type(exc).__name__}: {exc}"
        datasets = {"traceback": traceback.format_exc()}
        runlog.write_failed_log(path, config, error, overrides=overrides, datasets=datasets)
        return path, "failed", error
    data, gattrs = log_contents(result)
    failed = [c for c in result.cases if c.status != "complete"]
    error = "; ".join(f"{c.name}: step {c.failed_step}: {c.reason}" for c in failed) or None
    runlog.write_log(
        path,
        config_yaml=runlog.config_to_yaml(config),
        status=result.status,
        datasets=data,
        group_attrs=gattrs,
        attrs={"overrides": list(overrides)},
        error=error,
    )
    return path, result.status, error
