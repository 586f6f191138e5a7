"""The closed loop of Fig. 1, run for every case on the same random numbers.

:func:`run` takes a validated configuration (a plain dict, see :func:`msev_cli.schema.validate`)
and returns a :class:`RunResult`; :func:`execute` also writes the log and never raises on a
numerical failure. Neither touches Hydra.

The loop knows the plant only through the loop-plant protocol (:mod:`msev_cli.plant.loop`) and
the controller only through :class:`~msev_cli.controllers.base.Controller`: it allocates the
datasets that the controller declares, and takes everything plant-specific from the plant.
"""

from __future__ import annotations

import time
import traceback
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from . import controllers
from . import log as runlog
from .cache import check_kernels
from .errors import SimulationFailure
from .failures import (
    NUMERICAL_ERRORS,
    actuator_clip,
    bound_correction,
    case_outcome,
    correction_failure,
    loop_failure,
    numerical_reason,
    output_failure,
)
from .frames import CaseTables
from .metrics import (
    EVALUATION,
    HEALTH_SERIES,
    case_metrics,
    event_measures,
    health_metrics,
    health_series,
    theta_in_order,
)
from .model_error import MARKOV_SAMPLES
from .plant import kind_module
from .plant.scenario import CALM, event_sample, events_table

#: The datasets of every case, whatever its controller: (name, units: the plant's output or input).
LOOP_DATASETS = (
    ("y", "output"),
    ("u_dev", "input"),
    ("du", "input"),
    ("tracking_error", "output"),
)


#: The per-case datasets that a ``log=light`` log keeps: the series of the report's figures
#: (every run-level group, the metrics and the attributes are kept too; docs/log-format.md).
LIGHT_DATASETS = ("tracking_error", "du", "theta", "time_constant")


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
    """The record of one case: per-step arrays (with their units), safeguard counts and status."""

    name: str
    arrays: dict
    events: dict
    status: str = "complete"
    failed_step: int = -1
    reason: str = ""
    metrics: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    #: wall time of the controller per step (control and commit), seconds; not reproducible
    step_seconds: float = float("nan")
    #: the measures after the scenario's events, attributes of the case's group in the log
    #: (:func:`msev_cli.metrics.event_measures`: NaN without an event)
    attrs: dict = field(default_factory=dict)


def _resolve_units(units, plant):
    """``"output"`` and ``"input"`` replaced by the plant's units."""
    named = {"output": plant.output_units, "input": plant.input_units}
    return {key: named.get(value, value) for key, value in units.items() if value is not None}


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
    compiled=False,
    evaluation=None,
):
    """Run one case of the loop of Fig. 1 for ``samples`` steps.

    At step k: y(k) = plant output deviation + measurement noise; the controller asks for Δu(k);
    Δu is bounded by ``du_max``; the excitation is added; the plant applies it (through its
    actuator: saturating, and on the aircraft with a servo, lagging and rate-limited) and returns
    the deviation of its input, which the controller records. ``du_clips`` counts the steps whose
    correction ``du_max`` clipped or the plant's actuator limited
    (:meth:`~msev_cli.plant.loop.LoopPlant.input_limited`).

    A :class:`~msev_cli.errors.SimulationFailure` (raised by the plant, e.g. a stall), an output
    error beyond ``max_error``, a NaN or a singular matrix stops the case; its arrays keep NaN
    from that step on and the status, step and reason are recorded.

    Parameters
    ----------
    plant : msev_cli.plant.loop.LoopPlant
    controller : msev_cli.controllers.base.Controller
        It declares the datasets it logs (``controller.datasets``).
    samples : int
    streams : callable
        ``streams(purpose)`` -> :class:`numpy.random.Generator`, the same for every case.
    noise_var : float
        Variance of the white measurement noise.
    du_max : float, optional
        Bound on |Δu| (counted as ``du_clips``, with the steps the plant's actuator limited).
    excitation_std : float
        Standard deviation of the white excitation added to the input.
    max_error : float, optional
        |output deviation| beyond this stops the case as diverged.
    T : float
        Sampling period [s], for the datasets derived after the run.
    progress : bool
        A progress bar on stderr.
    compiled : bool
        Run the loop in :func:`msev_cli.compiled_loop.run_case_compiled` where it can run the
        case: bitwise the same results, without ``step_seconds`` (NaN) or a progress bar.
    evaluation : dict, optional
        The configuration's ``evaluation`` (J's weights, the transient of the bias and of the
        errors against the truth) for the case's metrics (:func:`msev_cli.metrics.case_metrics`,
        and the loop's health, :func:`msev_cli.metrics.health_metrics`, against
        :func:`true_theta` and the plant's
        :meth:`~msev_cli.plant.loop.LoopPlant.true_markov`, whose per-step errors the case logs
        too); None: :data:`msev_cli.metrics.EVALUATION`.
    """
    K, n = samples, controller.order
    plant.model_kept = n > 0  # a model-free law keeps no model to measure against the truth
    plant.start(K, streams)
    e_m = np.sqrt(noise_var) * streams("measurement").standard_normal(K)
    excitation = excitation_std * streams("excitation").standard_normal(K)
    arr = {name: np.full(K, np.nan) for name, _ in LOOP_DATASETS}
    per_step = [d for d in controller.datasets if d.per_step]
    for d in per_step:
        arr[d.name] = np.full(d.allocate_shape(K, n), np.nan)
    bound = float("inf") if du_max is None else du_max
    limit = float("inf") if max_error is None else max_error
    outcome, step_seconds = None, float("nan")
    if compiled:
        from . import compiled_loop  # its kernels load here, not when a configuration is validated

        outcome = compiled_loop.run_case_compiled(plant, controller, e_m, excitation, bound, limit,
                                                  arr)  # fmt: skip
        if outcome is None:
            _note_once(f"case {controller.name!r} runs in the Python loop: "
                       f"{compiled_loop.why_not_compiled(plant, controller)}")  # fmt: skip
    if outcome is None:
        *outcome, step_seconds = _python_loop(plant, controller, e_m, excitation, bound, limit,
                                              arr, progress)  # fmt: skip
    status, failed_step, reason, clips = outcome
    arr.update(plant.arrays())
    arr.update(controller.finish(arr, T))
    events = {**controller.events(), "du_clips": clips}
    result = CaseResult(controller.name, arr, events, status, failed_step, reason)
    result.step_seconds = step_seconds
    result.metrics = case_metrics(arr["tracking_error"], arr["du"], arr.get("saturated", None),
                                  du_clips=clips, evaluation=evaluation)  # fmt: skip
    errors = None
    if "theta" in arr:
        errors = health_series(arr["theta"], true_theta(plant, n, K),
                               plant.true_markov(K, MARKOV_SAMPLES))  # fmt: skip
        arr.update(errors)
    result.metrics.update(health_metrics(
        arr.get("closed_loop_radius"), arr.get("b_zero_radius"), errors,
        {**EVALUATION, **(evaluation or {})}["transient"],
    ))  # fmt: skip
    plant.finish_case(arr, result.metrics)
    units = {**dict(LOOP_DATASETS), **{d.name: d.units for d in controller.datasets},
             **dict.fromkeys(HEALTH_SERIES, "1")}  # fmt: skip
    result.units = _resolve_units({**units, **plant.units}, plant)
    return result


def true_theta(plant, order, samples):
    """The true plant's [a, b, d] in force at each step in the model's order, for the parameter
    error: the ARMAX test plant's (:meth:`~msev_cli.plant.loop.LoopPlant.true_parameters`,
    after the scenario's events the new ones), zero-padded, shape (``samples``, 3n); None for a
    plant without known parameters (the aircraft kinds) and for one whose polynomials are longer
    than the model's (no Θ of the model is the plant). With ``model.integral: constant`` the
    plant's c is left out, as the logged ``theta`` leaves ĉ out."""
    known = getattr(plant, "true_parameters", None)
    if known is None or order < 1:
        return None
    return theta_in_order(known(samples), order)


#: The notes given in this process (a Monte Carlo worker forks with those of its parent).
_NOTES: set = set()


def _note_once(text):
    """Log a one-line note once per process."""
    if text not in _NOTES:
        _NOTES.add(text)
        import logging

        logging.getLogger("msev").warning("msev: note: %s", text)


def _python_loop(plant, controller, e_m, excitation, bound, limit, arr, progress):
    """The loop of :func:`run_case`, step by step in Python: (status, failed_step, reason,
    clips, step_seconds). Its checks, bound and failure reasons are those of the compiled loop
    (:mod:`msev_cli.failures`)."""
    K, clips = len(e_m), 0
    failure = None
    spent, steps = 0.0, 0
    clock = time.perf_counter
    # the loop runs millions of times in a study: its arrays are looked up once
    y_log, u_log, du_log, e_log = (arr[name] for name, _ in LOOP_DATASETS)
    per_step = [(d.name, arr[d.name]) for d in controller.datasets if d.per_step]
    ks = tqdm(range(K), desc=controller.name, leave=False) if progress else range(K)
    for k in ks:
        try:
            y_true = plant.output(k)
            why = output_failure(y_true, limit)
            if why:
                raise loop_failure(why, k, y_true, limit)
            y = y_true + e_m[k]
            start = clock()
            du = controller.control(y)
            spent += clock() - start
            why = correction_failure(du)
            if why:
                raise loop_failure(why, k, y_true, limit)
            du, clipped = bound_correction(du, bound)
            clips += clipped
            u = plant.apply(k, du + excitation[k])
            clips += actuator_clip(clipped, plant.input_limited(k))
            start = clock()
            controller.commit(u)
            spent += clock() - start
            steps += 1
        except SimulationFailure as exc:
            failure = exc
            break
        except NUMERICAL_ERRORS as exc:
            failure = SimulationFailure(k, numerical_reason(exc))
            break
        diag = controller.diagnostics()
        y_log[k], u_log[k], du_log[k], e_log[k] = y, u, du, y_true
        for name, values in per_step:
            values[k] = diag[name]
    status, failed_step, reason = case_outcome(failure)
    return status, failed_step, reason, clips, (spent / steps if steps else float("nan"))


@dataclass
class RunResult(CaseTables):
    """A run in memory: what :func:`run` (and :func:`msev_cli.run`) returns, and what
    :func:`write_run_log` writes as ``log.h5``; :class:`msev_cli.log.RunLog` is that log read back.

    ``frame(case)`` and ``metrics`` are those of a :class:`~msev_cli.log.RunLog`
    (:class:`~msev_cli.frames.CaseTables`).

    Attributes
    ----------
    config : dict
        The validated configuration.
    time : ndarray, shape (K,)
        t_k = kT [s].
    case_results : list of CaseResult
        Every case, in the order run.
    groups : dict
        Run-level datasets from the plant: HDF5 path -> array or (array, units).
    extra : dict
        Run-level group attributes from the plant: group path -> attributes.
    plant_kind : str
        The plant kind, recorded as the log's root attribute ``plant_kind``.
    input_symbol, input_units : str
        The plant's input symbol (mathtext) and units, the log's root attributes of those names.
    path : pathlib.Path or None
        The log written of it (:func:`write_run_log`; :func:`msev_cli.run` given ``log``).
    """

    config: dict
    time: np.ndarray
    case_results: list
    groups: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    plant_kind: str = ""
    input_symbol: str = ""
    input_units: str = ""
    path: Path | None = None

    @property
    def cases(self) -> list[str]:
        """The case names, in the order run."""
        return [c.name for c in self.case_results]

    @property
    def status(self) -> str:
        """``complete``, or ``failed`` when a case failed."""
        return "complete" if all(c.status == "complete" for c in self.case_results) else "failed"

    def case(self, name) -> CaseResult:
        """The :class:`CaseResult` of case ``name``; KeyError for a case the run does not have."""
        self._check_case(name)
        return self.case_results[self.cases.index(name)]

    def _case_arrays(self, name):
        return self.case(name).arrays

    def _case_record(self, name):
        case = self.case(name)
        return {"status": case.status, "failed_step": case.failed_step, "metrics": case.metrics,
                "du_clips": case.events.get("du_clips", 0)}  # fmt: skip

    def __repr__(self):
        return f"RunResult(cases={self.cases}, status={self.status!r}, path={self.path})"


def run(config, progress=False, compiled=False):
    """Simulate every case of a validated configuration on common random numbers.

    Parameters
    ----------
    config : dict
        A configuration validated by :func:`msev_cli.schema.validate`.
    progress : bool
        Progress bars on stderr.
    compiled : bool
        The compiled loop where it runs a case (:func:`run_case`).

    Returns
    -------
    RunResult
    """
    check_kernels()  # numba's disk cache of msev's kernels fresh, once per process
    K, seed, order = config["samples"], config["seed"], config["model"]["order"]
    plant = kind_module(config["plant"]["kind"]).build(config, progress)
    cases = []
    for name in config["cases"]:
        _, spec = controllers.case(name)
        controller = controllers.make_controller(name, config, plant.prior(order, spec.adapts))
        cases.append(
            run_case(
                plant,
                controller,
                K,
                lambda purpose: stream(seed, purpose),
                config["noise"]["var"],
                du_max=controllers.settings(name, config)["du_max"],
                excitation_std=plant.excitation_std,
                max_error=config["max_error"],
                T=config["T"],
                progress=progress,
                compiled=compiled,
                evaluation=config.get("evaluation"),
            )
        )
    plant.finish_run(cases)
    scenario = config.get("scenario") or CALM
    samples = [event_sample(e["t"], config["T"]) for e in scenario["events"]]
    transient = {**EVALUATION, **(config.get("evaluation") or {})}["transient"]
    for case in cases:
        case.attrs = event_measures(case.arrays["tracking_error"], samples, config["T"], transient)
    groups, attrs = dict(plant.groups), dict(plant.attrs)
    table, columns = events_table(scenario["events"], plant.scenario_columns, config["T"])
    groups["scenario/events"] = table
    attrs["scenario"] = {"name": scenario["name"], "columns": columns,
                         "units": ["s", "1", *plant.scenario_units]}  # fmt: skip
    time = np.arange(K) * config["T"]
    return RunResult(config, time, cases, groups, attrs, plant.kind, plant.input_symbol,
                     plant.input_units)  # fmt: skip


def log_contents(result: RunResult):
    """Datasets and group attributes of the log of ``result`` (see docs/log-format.md), at the
    configuration's ``log`` level: ``full``, or ``light`` (per case, :data:`LIGHT_DATASETS`
    only)."""
    light = result.config.get("log", "full") == "light"
    data = {"time": (result.time, "s")}
    gattrs = {"cases": {"order": result.cases}, "metrics": {}}
    for case in result.case_results:
        for key, value in case.arrays.items():
            if light and key not in LIGHT_DATASETS:
                continue
            units = case.units.get(key)
            data[f"cases/{case.name}/{key}"] = value if units is None else (value, units)
        for key, value in case.metrics.items():
            data[f"metrics/{case.name}/{key}"] = np.float64(value)
        gattrs[f"cases/{case.name}"] = {
            "status": case.status,
            "failed_step": case.failed_step,
            "reason": case.reason,
            "step_seconds": float(case.step_seconds),
            **{f"events_{k}": int(v) for k, v in case.events.items()},
            **{k: float(v) for k, v in case.attrs.items()},
        }
    for path, value in result.groups.items():
        data[path] = value
    gattrs.update(result.extra)
    return data, gattrs


def execute(config, out_dir, progress=False, overrides=(), compiled=False):
    """Run a validated configuration and write ``out_dir/log.h5``; return (path, status, error).

    ``overrides`` (the job's command-line overrides) are stored as the root attribute
    ``overrides`` so that a sweep report can tabulate jobs by them. ``compiled``: as :func:`run`.

    Any exception during the run is caught and written into a failed log with its message, so
    that nothing is lost and a sweep can go on.
    """
    return execute_cases(config, out_dir, progress, overrides, compiled)[:3]


def execute_cases(config, out_dir, progress=False, overrides=(), compiled=False):
    """:func:`execute`, and what the log says of each case: ``(path, status, error, cases)``
    with ``cases`` the case name -> ``(status, RMS tracking error)``, in the order run (empty
    when the run raised). A Monte Carlo run tabulates its seeds from these, without reading the
    logs back."""
    path = Path(out_dir) / runlog.LOG_NAME
    try:
        result = run(config, progress=progress, compiled=compiled)
    except Exception as exc:  # noqa: BLE001 - every failure is recorded, none is fatal
        error = f"{type(exc).__name__}: {exc}"
        datasets = {"traceback": traceback.format_exc()}
        runlog.write_failed_log(path, config, error, overrides=overrides, datasets=datasets)
        return path, "failed", error, {}
    error = write_run_log(result, path, overrides)
    cases = {c.name: (c.status, float(c.metrics.get("rms_tracking_error", float("nan"))))
             for c in result.case_results}  # fmt: skip
    return path, result.status, error, cases


def write_run_log(result: RunResult, path, overrides=()):
    """Write the log of ``result`` to ``path`` (atomically) and record it as ``result.path``;
    return the error text of its failed cases, or None."""
    data, gattrs = log_contents(result)
    failed = [c for c in result.case_results if c.status != "complete"]
    error = "; ".join(f"{c.name}: step {c.failed_step}: {c.reason}" for c in failed) or None
    runlog.write_log(
        path,
        config_yaml=runlog.config_to_yaml(result.config),
        status=result.status,
        datasets=data,
        group_attrs=gattrs,
        attrs={
            "overrides": list(overrides),
            "plant_kind": result.plant_kind,
            "input_symbol": result.input_symbol,
            "input_units": result.input_units,
            "scenario": (result.config.get("scenario") or CALM)["name"],
        },  # fmt: skip
        error=error,
    )
    result.path = Path(path)
    return error
