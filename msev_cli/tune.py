"""Fair tuning: every controller's weights by Optuna's multi-objective TPE, with the same budget.

:func:`tune` searches the weights of one case (a law's parameters, applied to that case alone
through ``controller.case_overrides``) for its Pareto front (issue 21 §3, :mod:`msev_cli.tune_front`):
two objectives, the means over the training seeds of the RMS tracking error and of the RMS
correction Δu, both minimised, under two constraints (Optuna 5's ``Trial.set_constraint``): the
correction limited on at most 5 % of the steps of every seed, and no seed failed. Every case gets
the same budget: the same number of trials on the same seeds, for each sampler seed. Each trial
also records, as user attributes, the mean evaluation cost J of the configuration
(``evaluation``), the mean RMS Δu rate, the limited fraction, the constraint values and what its
law records (:attr:`~msev_cli.controllers.base.Tuning.records`: the smallest eigenvalue of the
stage cost's joint weight for MSEV and LQG).

The study is stored (SQLite, another Optuna RDB, or a journal file:
:func:`~msev_cli.tune_storage.storage_spec`), so a stopped tuning resumes where it stopped, and
processes that share the storage, on one machine or several, share the study and its budget.
:func:`pool` joins the studies of one case over its sampler seeds into its front and chooses its
point, the front's point of least J; :func:`~msev_cli.tune_preset.preset_text` turns the chosen
points of several cases into a ``controller`` preset that ``msev run controller=<name>`` takes, with
every case's front stored in it (``controller.front``).

A study is named after the whole experiment (:func:`study_name`): the case, the plant and its
preset, and a hash of everything its objectives depend on (:func:`experiment`: the validated
configuration without the keys the search sets and without ``controller.front``, the training
seeds, the objectives, the search space and the sampler seed). Tuning again resumes a study only
for the same experiment; any other is a study of its own, so a result is never another
experiment's. With one worker a tuning is deterministic: each trial's sampler is seeded from the
study's name, the sampler seed and the trial's number, so that a resumed tuning also asks the
same trials as one that ran through.

Search spaces: each law declares its own, with how its search values map to its configuration
keys (:class:`~msev_cli.controllers.base.Tuning`, ``Law(tuning=...)``; docs/tuning.md tabulates
them); the bound ``du_max`` is not searched: it is one value for every case of a run
(issue 21 §1, ``controller.case_overrides`` refuses it). This module names no
law and no case: a case has nothing to tune when its law declares no search space or the case
says so (``Case(tunable=False)``). On request (``estimator``, ``msev tune --estimator``), a case
that identifies its model online also searches the estimator's tracking options
(:data:`~msev_cli.controllers.self_tuning.ESTIMATOR_SEARCH`, issue 22 §4): opt-in, because they
make another space, so another study, and the default one keeps its studies.

The first trial of every study is the untuned default, so the study shows what tuning gains: the
untuned and the tuned points are both trials of the same study, on the same training seeds.
(When a resumed study's untuned settings differ from those it started from, their trial is added.)
A seed whose case fails (diverges) counts as the worst a case can do (:func:`failed_seed`): RMS e
``max_error``, RMS Δu the bound ``du_max``; finite, never NaN, and the trial is infeasible.

Why Optuna itself and not Hydra's Optuna sweeper: hydra-optuna-sweeper 1.3 pins optuna < 3, its
SQLite storage then needs SQLAlchemy < 2, and a NaN objective crashes its whole sweep. The current
Optuna (5.0) with SQLAlchemy 2 runs here directly; each trial is a plain function call on a plain
configuration (no Hydra composition per trial), which also keeps a trial cheap.
"""

from __future__ import annotations

import copy
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from . import tune_front
from .cache import content_key
from .controllers import case as resolve_case
from .controllers import case_names
from .controllers.self_tuning import (
    ESTIMATOR_TUNING,
    estimator_options,
    estimator_space,
    tunes_estimator,
)
from .errors import MsevError
from .tune_preset import PRESET_MARKER, TUNED_KEYS, preset_text, written_by_tune
from .tune_storage import fail_stale, is_journal, open_storage, process, quiet, storage_spec

__all__ = [
    "OBJECTIVE",
    "PRESET_MARKER",
    "TuneResult",
    "default_params",
    "estimator_cases",
    "evaluate",
    "experiment",
    "failed_seed",
    "is_journal",
    "measure",
    "overrides_of",
    "penalty",
    "pool",
    "preset_text",
    "search_space",
    "storage_spec",
    "study_name",
    "tune",
    "written_by_tune",
]

#: What a trial minimises and under which constraints; part of a study's identity
#: (:func:`experiment`).
OBJECTIVE = (
    "minimise the means over the training seeds of rms_tracking_error and rms_correction (a failed "
    "seed max_error and du_max), subject to du_limited_fraction <= "
    f"{tune_front.LIMITED_MAX} on every seed, no failed seed, and the law without a solution on "
    f"at most {tune_front.LIMITED_MAX} of every seed's steps"
)

#: The directions of the objectives of a study: RMS e and RMS Δu, both minimised.
DIRECTIONS = ("minimize", "minimize")

#: Keys of the configuration that a trial replaces or that change no result: not part of a study's
#: identity. (``cases``: a trial runs its case alone; ``seed``: the training seeds are.)
_NOT_THE_EXPERIMENT = ("seed", "cases", "progress", "cache_dir")


def estimator_cases():
    """The cases whose estimator ``msev tune --estimator`` can search: those that identify their
    model online (:func:`~msev_cli.controllers.self_tuning.tunes_estimator`), in registration
    order."""
    return tuple(c for c in case_names() if tunes_estimator(*resolve_case(c)))


def _space(case_name, estimator=()):
    """``(law, space)`` of a case: its law's search space without the parameters that the case
    fixes in its options (the bound ``du_max`` is run-wide and not tuned, issue 21 §1), and with
    ``estimator`` options (opt-in, :func:`~msev_cli.controllers.self_tuning.estimator_space`),
    their parameters after the law's; only for a case that identifies its model online."""
    law, spec = resolve_case(case_name)
    if not spec.tunable:
        raise MsevError(f"case {case_name!r} has nothing to tune")
    space = {}
    if law.tuning is not None:
        space = {name: rng for name, rng in law.tuning.space.items()
                 if spec.options.get(name) is None}  # fmt: skip
    if estimator:
        extra = estimator_space(estimator)  # a ConfigError for an unknown option
        if not tunes_estimator(law, spec):
            raise MsevError(f"--estimator {','.join(estimator)}: case {case_name!r} does not "
                            f"identify a model online, so it has no estimator to tune (the "
                            f"cases that do: {', '.join(estimator_cases())})")  # fmt: skip
        space.update(extra)
    if not space:  # MV: λ = 0 is the case's, and the bound is not tuned
        hint = " but its estimator (--estimator)" if tunes_estimator(law, spec) else ""
        raise MsevError(f"case {case_name!r} has nothing to tune{hint}")
    return law, space


def search_space(case_name, estimator=()):
    """The search space of a case, with the parameters of the ``estimator`` options
    (:func:`_space`): parameter -> ``(scale, low, high)``, in the order searched; MsevError for
    a case with nothing to tune."""
    return dict(_space(case_name, estimator)[1])


def overrides_of(case_name, params):
    """The ``controller.case_overrides`` entry of a case for the search values ``params``: its
    law's keys and, for those of the estimator's options, ``estimator``."""
    law, spec = resolve_case(case_name)
    out = {} if law.tuning is None else dict(law.tuning.overrides(params))
    if tunes_estimator(law, spec):
        out.update(ESTIMATOR_TUNING.overrides(params))
    return out


def default_params(case_name, config, estimator=()):
    """The search values of the case's current (untuned) settings, clipped into the space; the
    estimator's as the case runs them (its ``controller.estimator``, the ``model``'s where
    null)."""
    from .controllers import settings

    law, space = _space(case_name, estimator)
    ctrl = settings(case_name, config)
    values = {} if law.tuning is None else dict(law.tuning.defaults(ctrl))
    if estimator:
        values.update(ESTIMATOR_TUNING.defaults(
            {"estimator": estimator_options(config["model"], ctrl)}))  # fmt: skip
    values = {k: v for k, v in values.items() if k in space}
    return {k: float(min(max(v, space[k][1]), space[k][2])) for k, v in values.items()}


def experiment(case_name, config, seeds, sampler_seed=0, estimator=()):
    """What the objectives of ``case_name`` depend on, as a JSON-able dict: the validated
    ``config`` without the keys that a trial sets (the case's ``controller.case_overrides`` entry
    replaces the ``controller`` keys it names, ``estimator`` too when ``estimator`` options are
    searched, and a trial runs the case alone, so no ``case_overrides`` entry counts), without
    the stored fronts (``controller.front``) and without :data:`_NOT_THE_EXPERIMENT`, plus the
    training ``seeds``, the :data:`OBJECTIVE`, the case's search space (with the ``estimator``
    options' parameters: another study) and the ``sampler_seed``."""
    _, space = _space(case_name, estimator)
    tuned = overrides_of(case_name, {name: low for name, (_, low, _) in space.items()})
    cfg = {k: v for k, v in config.items() if k not in _NOT_THE_EXPERIMENT}
    cfg["controller"] = {k: v for k, v in config["controller"].items()
                         if k not in TUNED_KEYS and k not in tuned}  # fmt: skip
    return {"case": case_name, "objective": OBJECTIVE, "seeds": [int(s) for s in seeds],
            "space": {k: list(v) for k, v in space.items()}, "config": cfg,
            "sampler_seed": int(sampler_seed)}  # fmt: skip


def study_name(case_name, config, seeds, sampler_seed=0, estimator=()):
    """The name of the study of ``case_name`` on this experiment, sampler seed and ``estimator``
    options: ``"{case}-{plant}[-{plant preset}]-{hash}"``, the hash 12 hex digits of that of
    :func:`experiment`."""
    plant = config["plant"]
    label = str(plant.get("name", plant.get("kind")))
    preset = plant.get("preset")
    if preset and preset != label:
        label += f"-{preset}"
    key = content_key(experiment(case_name, config, seeds, sampler_seed, estimator))
    return f"{case_name}-{label}-{key[:12]}"


def penalty(config):
    """The RMS tracking error of a seed whose case failed: ``max_error`` (output units)."""
    return float(config["max_error"])


def failed_seed(config, metrics):
    """The measures of a seed whose case failed: the worst that a case within the run's bound can
    do. RMS e is :func:`penalty`; RMS Δu is the bound ``controller.du_max`` (|Δu| <= du_max at
    every step, so no seed that ran through has more) and its rate twice the bound; with no bound
    (``du_max: null``), the seed's own over the steps it ran (0 if none is finite). J is the
    configuration's cost of those (:func:`msev_cli.metrics.evaluation_cost`), the limited fraction
    the seed's own over the steps it ran (1 if none)."""
    from .metrics import evaluation_cost

    def own(key, fallback):
        value = metrics.get(key, float("nan"))
        return float(value) if np.isfinite(value) else fallback

    bound = config["controller"].get("du_max")
    du = float(bound) if bound is not None else own("rms_correction", 0.0)
    rate = 2.0 * float(bound) if bound is not None else own("rms_correction_rate", 0.0)
    weights = config["evaluation"]
    e = penalty(config)
    return {"rms_e": e, "rms_du": du, "rms_rate": rate, "limited": own("du_limited_fraction", 1.0),
            "J": evaluation_cost(e**2, du**2, rate**2, weights["rho_u"], weights["rho_r"]),
            "failed": True}  # fmt: skip


def _trial_config(case_name, config, params):
    """``config`` with the case alone and its search values ``params`` applied."""
    cfg = copy.deepcopy(config)
    cfg["cases"] = [case_name]
    cfg["progress"] = False
    overrides = {**cfg["controller"].get("case_overrides", {})}
    overrides[case_name] = overrides_of(case_name, params)
    cfg["controller"] = {**cfg["controller"], "case_overrides": overrides}
    return cfg


#: The measures of a seed: key -> the case's metric (msev_cli/metrics.py).
_MEASURES = {"rms_e": "rms_tracking_error", "rms_du": "rms_correction",
             "rms_rate": "rms_correction_rate", "limited": "du_limited_fraction",
             "J": "evaluation_cost"}  # fmt: skip


def evaluate(case_name, config, params, seeds):
    """The measures of ``case_name`` with the search values ``params`` on each of ``seeds``: a
    list of dicts ``rms_e``, ``rms_du``, ``rms_rate``, ``limited``, ``J``, ``failed`` (a failed
    seed's from :func:`failed_seed`) and ``law_failed`` (the fraction of its steps at which the
    law had no solution, :data:`~msev_cli.tune_front.LAW_FAILURES`)."""
    from .schema import validate
    from .simulate import run

    cfg = _trial_config(case_name, config, params)
    out = []
    for seed in seeds:
        cfg["seed"] = int(seed)
        case = run(validate(cfg)).case_results[0]
        values = {k: float(case.metrics.get(m, float("nan"))) for k, m in _MEASURES.items()}
        ok = case.status == "complete" and all(np.isfinite(v) for v in values.values())
        seed_out = {**values, "failed": False} if ok else failed_seed(cfg, case.metrics)
        steps = max(1, len(case.arrays.get("tracking_error", ())))
        seed_out["law_failed"] = sum(int(case.events.get(k, 0))
                                     for k in tune_front.LAW_FAILURES) / steps  # fmt: skip
        out.append(seed_out)
    return out


def measure(case_name, config, params, seeds):
    """What a trial of ``case_name`` with the search values ``params`` records: ``values`` (its
    objectives, the means over ``seeds`` of RMS e and RMS Δu) and ``attrs`` (its user attributes:
    the means of J and of the RMS Δu rate, the largest and the mean limited fraction, the failed
    seeds, the :func:`~msev_cli.tune_front.constraints`, the per-seed measures, and what the law
    records)."""
    from .controllers import settings
    from .schema import validate

    per_seed = evaluate(case_name, config, params, seeds)
    column = {k: [float(s[k]) for s in per_seed] for k in _MEASURES}
    failed = sum(bool(s["failed"]) for s in per_seed)
    attrs = {
        "J": float(np.mean(column["J"])),
        "rms_rate": float(np.mean(column["rms_rate"])),
        "limited": float(max(column["limited"])),
        "limited_mean": float(np.mean(column["limited"])),
        "failed": int(failed),
        "law_failed": float(max(s["law_failed"] for s in per_seed)),
        "constraints": tune_front.constraints(
            column["limited"], failed, [s["law_failed"] for s in per_seed]
        ),  # fmt: skip
        "per_seed": column,
        "seeds": [int(s) for s in seeds],
    }
    law, _ = resolve_case(case_name)
    if law.tuning is not None and law.tuning.records is not None:
        cfg = validate(_trial_config(case_name, config, params))
        attrs.update(law.tuning.records(settings(case_name, cfg)))
    return {"values": [float(np.mean(column["rms_e"])), float(np.mean(column["rms_du"]))],
            "attrs": attrs}  # fmt: skip


def _suggest(trial, space):
    return {name: trial.suggest_float(name, low, high, log=scale == "log")
            for name, (scale, low, high) in space.items()}  # fmt: skip


def _complete(study):
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def _budget_spent(study, budget):
    """Whether the study holds ``budget`` trials that completed or are running, in any process,
    with none waiting (the enqueued untuned default runs even beyond the budget)."""
    import optuna

    state = optuna.trial.TrialState
    states = [t.state for t in study.get_trials(deepcopy=False)]
    spent = sum(s in (state.COMPLETE, state.RUNNING) for s in states)
    return spent >= budget and state.WAITING not in states


def _trial_seed(name, sampler_seed, worker, number):
    """The sampler's seed for the trial ``number`` of the study ``name`` (of the sampler seed
    ``sampler_seed``), asked by ``worker``: the same trial on the same history whether or not the
    tuning was resumed; no two trials of a study share one, however many processes ask them."""
    return int(content_key([name, int(sampler_seed), int(worker), int(number)])[:8], 16)


def _sampler(seed):
    """The TPE sampler of a trial, seeded. (It takes the constraints from the trials themselves,
    :meth:`optuna.trial.Trial.set_constraint`: Optuna 5 deprecates ``constraints_func``.)"""
    import optuna

    return optuna.samplers.TPESampler(seed=int(seed))


def _worker(case_name, config, seeds, n_trials, url, name, worker, budget=None, sampler_seed=0,
            estimator=()):  # fmt: skip
    """One process of a parallel study: up to ``n_trials`` trials of the study ``name`` (of the
    case's space with the ``estimator`` options), and none once the study holds ``budget``
    trials (:func:`_budget_spent`: those that other processes, on this machine or others, run
    count too)."""
    import optuna

    quiet()
    _, space = _space(case_name, estimator)
    study = optuna.load_study(study_name=name, storage=open_storage(url),
                              sampler=_sampler(_trial_seed(name, sampler_seed, worker, -1)))  # fmt: skip
    who = process()

    def objective(trial):
        # the sampler seeded from this trial's number, which no other process's trial has
        study.sampler = _sampler(_trial_seed(name, sampler_seed, worker, trial.number))
        trial.set_user_attr("process", who)
        record = measure(case_name, config, _suggest(trial, space), seeds)
        for key, value in record["attrs"].items():
            trial.set_user_attr(key, value)
        for key, value in zip(tune_front.CONSTRAINTS, record["attrs"]["constraints"], strict=True):
            trial.set_constraint(key, value)
        return tuple(record["values"])

    if worker:
        # the enqueued untuned trial is worker 0's: two workers that take it at the same moment
        # would both run it on SQLite, which has no row locks (the second fails to finish it)
        waiting = (optuna.trial.TrialState.WAITING,)
        deadline = time.monotonic() + 60
        while study.get_trials(deepcopy=False, states=waiting) and time.monotonic() < deadline:
            time.sleep(0.1)
    for _ in range(n_trials):
        if budget is not None and _budget_spent(study, budget):
            break
        study.optimize(objective, n_trials=1, catch=())
    return worker


def _is_default(trial, defaults):
    """Whether ``trial`` is the untuned default trial of the settings whose search values are
    ``defaults``."""
    return (
        bool(trial.user_attrs.get("default"))
        and trial.params.keys() == defaults.keys()
        and all(np.isclose(trial.params[k], v, rtol=1e-12, atol=0.0) for k, v in defaults.items())
    )


def _untuned_trial(study, storage, defaults, seeds, poll=0.5):
    """The completed untuned trial of the study on ``seeds``; when another process (sharing the
    storage) runs it, waited for, as long as any trial of the study took thrice and 30 s more;
    None if it does not complete by then."""
    import optuna

    def find():
        return next((t for t in _complete(study)
                     if t.user_attrs.get("seeds") == seeds and _is_default(t, defaults)), None)  # fmt: skip

    def running():
        return any(_is_default(t, defaults) for t in study.get_trials(
            deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)))  # fmt: skip

    longest = max((t.duration.total_seconds() for t in _complete(study) if t.duration),
                  default=0.0)  # fmt: skip
    deadline = time.monotonic() + 3 * longest + 30
    found = find()
    while found is None and running() and time.monotonic() < deadline:
        time.sleep(poll)
        fail_stale(study, storage)
        found = find()
    return found


def _point(trial, sampler_seed):
    """A trial as a point of a front: ``rms_e``, ``rms_du``, ``J``, ``sampler_seed``, ``trial``
    (its number), ``params`` and ``feasible``."""
    return {"rms_e": float(trial.values[0]), "rms_du": float(trial.values[1]),
            "J": float(trial.user_attrs["J"]), "sampler_seed": int(sampler_seed),
            "trial": int(trial.number), "params": dict(trial.params),
            "feasible": tune_front.feasible(trial.user_attrs["constraints"])}  # fmt: skip


class TuneResult(dict):
    """What :func:`tune` found in one study: ``case``, ``study`` (its name), ``sampler_seed``,
    ``seeds`` (the training seeds of every trial counted), ``trials``, ``feasible`` (how many
    of them are), ``default`` (the untuned trial's point), ``front`` (its feasible
    non-dominated points, by RMS e), ``chosen`` (the front's point of least J, None without a
    feasible trial), ``params`` and ``overrides`` (the chosen point's search values and its
    ``controller.case_overrides`` entry, None without one) and ``seconds``. A point is a dict
    ``rms_e``, ``rms_du``, ``J``, ``sampler_seed``, ``trial``, ``params``, ``feasible``."""


def tune(case_name, config, *, trials=40, seeds=range(5), jobs=2, storage, progress=False,
         sampler_seed=0, estimator=()):  # fmt: skip
    """Tune one case with Optuna's multi-objective TPE; return a :class:`TuneResult`.

    Parameters
    ----------
    case_name : str
        A registered case with something to tune (:func:`search_space`).
    config : dict
        A validated configuration: the experiment the weights are tuned for.
    trials : int
        The budget: trials of the study, the untuned default included (the same for every case
        and sampler seed).
    seeds : iterable of int
        The training seeds; the objectives are the mean RMS e and RMS Δu over them.
    jobs : int
        Worker processes; the trials run in parallel.
    storage : str
        An Optuna RDB URL, e.g. ``sqlite:///runs/tune/study.db``, or the path of a journal file
        (``*.journal``, ``*.log``: :func:`storage_spec`). The study is named after the experiment
        (:func:`study_name`); tuning the same experiment again with the same storage resumes it,
        and any other experiment gets a study of its own. Processes that share the storage (on
        one machine or, through a journal file on a shared filesystem, on several) share the
        study and its budget: none starts a trial once the study holds ``trials``.
    progress : bool
        Print a line per completed trial on stderr.
    sampler_seed : int
        The seed of the study's sampler; each sampler seed is a study of its own.
    estimator : sequence of str
        Estimator options to search besides the law's weights (opt-in; names of
        :data:`~msev_cli.controllers.self_tuning.ESTIMATOR_SEARCH`), for a case that identifies
        its model online (``mv`` too, which has nothing else to tune); another study than
        without them.
    """
    import sys

    import optuna

    quiet()
    estimator = tuple(estimator)
    _space(case_name, estimator)
    seeds = [int(s) for s in seeds]
    name = study_name(case_name, config, seeds, sampler_seed, estimator)
    study = optuna.create_study(study_name=name, storage=open_storage(storage),
                                load_if_exists=True, directions=list(DIRECTIONS),
                                sampler=_sampler(_trial_seed(name, sampler_seed, 0, -1)))  # fmt: skip
    fail_stale(study, storage)
    defaults = default_params(case_name, config, estimator)
    live = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.WAITING,
            optuna.trial.TrialState.RUNNING)  # fmt: skip
    if not any(t.state in live and _is_default(t, defaults) for t in study.get_trials()):
        study.enqueue_trial(defaults, user_attrs={"default": True})
    if progress:
        print(f"msev tune {case_name}: study {name}", file=sys.stderr)
    start = time.perf_counter()
    remaining = trials - len(_complete(study))
    if not any(_is_default(t, defaults) for t in _complete(study)):
        remaining = max(remaining, 1)  # the untuned default is always a trial of the study
    workers = max(1, min(int(jobs), remaining))
    args = (case_name, config, seeds)
    if remaining > 0 and workers == 1:  # in this process: no worker to start
        _worker(*args, remaining, storage, name, 0, trials, sampler_seed, estimator)
    elif remaining > 0:
        shares = [remaining // workers + (w < remaining % workers) for w in range(workers)]
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_worker, *args, n, storage, name, w, trials, sampler_seed,
                                   estimator) for w, n in enumerate(shares)]  # fmt: skip
            seen = 0
            while not all(f.done() for f in futures):
                time.sleep(0.5)
                n = len(_complete(study))
                if progress and n != seen:
                    print(f"msev tune {case_name}: {n}/{trials} trials", file=sys.stderr)
                    seen = n
            for f in futures:
                f.result()
    default = _untuned_trial(study, storage, defaults, seeds)
    if default is None:  # asked by another process that is still running (or just killed)
        raise MsevError(f"study {name}: its untuned trial is still running in another process; "
                        "run msev tune again when that one ends")  # fmt: skip
    # every point compared is a trial of this study on these seeds
    points = [
        _point(t, sampler_seed) for t in _complete(study) if t.user_attrs.get("seeds") == seeds
    ]
    front = tune_front.front(points)
    chosen = tune_front.least_cost(front)
    return TuneResult(
        case=case_name, study=name, sampler_seed=int(sampler_seed), seeds=seeds,
        trials=len(points), feasible=sum(p["feasible"] for p in points),
        default=_point(default, sampler_seed), front=front, chosen=chosen,
        params=None if chosen is None else dict(chosen["params"]),
        overrides=None if chosen is None else overrides_of(case_name, chosen["params"]),
        seconds=time.perf_counter() - start,
    )  # fmt: skip


def pool(results):
    """The studies of one case over its sampler seeds (:class:`TuneResult` s), joined: a dict
    ``case``, ``front`` (the points of their fronts that no other point of them dominates, by RMS
    e), ``chosen`` (the pooled front's point of least J, None when no study has a feasible trial),
    ``overrides`` (its ``controller.case_overrides`` entry, or None), ``default`` (the untuned
    point), ``studies`` (their names), ``per_sampler_seed`` (sampler seed -> that study's chosen
    point, or None) and
    ``spread`` (``min``, ``max``, ``ratio`` of those studies' chosen J, None with fewer than one
    chosen point)."""
    if not results:
        raise MsevError("pool: no study to join")
    (case_name,) = {r["case"] for r in results}
    front = tune_front.front([p for r in results for p in r["front"]])
    chosen = tune_front.least_cost(front)
    costs = [r["chosen"]["J"] for r in results if r["chosen"] is not None]
    spread = None
    if costs:
        low, high = min(costs), max(costs)
        spread = {"min": low, "max": high, "ratio": high / low if low > 0 else float("inf")}
    return {
        "case": case_name, "front": front, "chosen": chosen, "default": results[0]["default"],
        "overrides": None if chosen is None else overrides_of(case_name, chosen["params"]),
        "per_sampler_seed": {r["sampler_seed"]: r["chosen"] for r in results}, "spread": spread,
        "studies": [r["study"] for r in results],
    }  # fmt: skip
