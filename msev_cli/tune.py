"""Fair tuning: every controller's weights by Optuna's TPE sampler, with the same budget.

:func:`tune` searches the weights of one case (a law's parameters, applied to that case alone
through ``controller.case_overrides``) to minimise the mean RMS tracking error over the training
seeds. Every case gets the same budget: the same number of trials on the same seeds. The study is
stored in SQLite, so a stopped tuning resumes where it stopped. :func:`preset_text` turns the best
values of several cases into a ``controller`` preset that ``msev run controller=<name>`` takes.

Search spaces: each law declares its own, with how its search values map to its configuration
keys (:class:`~msev_cli.controllers.base.Tuning`, ``Law(tuning=...)``; docs/tuning.md tabulates
them), and every law's cases search the bound ``du_max`` besides, log-uniform in
:data:`DU_MAX_SPACE` (rad on the aircraft: up to the elevator's own bound). This module names no
law and no case: a case has nothing to tune when its law declares no search space or the case
says so (``Case(tunable=False)``).

The first trial of every study is the untuned default, so the study shows what tuning gains.
A seed whose case fails (diverges) counts as :func:`penalty` = ``max_error``, the divergence
threshold of the run: finite, never NaN, and worse than any completed case.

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

from .controllers import case as resolve_case
from .errors import MsevError

__all__ = [
    "DU_MAX_SPACE",
    "TuneResult",
    "default_params",
    "overrides_of",
    "penalty",
    "preset_text",
    "search_space",
    "tune",
]

#: The search range of the bound ``du_max`` that every law shares: (scale, low, high).
DU_MAX_SPACE = ("log", 5e-3, 0.25)


def _space(case_name):
    """``(law, space)`` of a case: its law's search space without the parameters that the case
    fixes in its options, then ``du_max``."""
    law, spec = resolve_case(case_name)
    if law.tuning is None or not spec.tunable:
        raise MsevError(f"case {case_name!r} has nothing to tune")
    space = {name: rng for name, rng in law.tuning.space.items()
             if spec.options.get(name) is None}  # fmt: skip
    space["du_max"] = DU_MAX_SPACE
    return law, space


def search_space(case_name):
    """The search space of a case: parameter -> ``(scale, low, high)``, in the order searched;
    MsevError for a case with nothing to tune."""
    return dict(_space(case_name)[1])


def overrides_of(case_name, params):
    """The ``controller.case_overrides`` entry of a case for the search values ``params``."""
    law, _ = _space(case_name)
    return {"du_max": float(params["du_max"]), **law.tuning.overrides(params)}


def default_params(case_name, config):
    """The search values of the case's current (untuned) settings, clipped into the space."""
    from .controllers import settings

    law, space = _space(case_name)
    ctrl = settings(case_name, config)
    du_max = ctrl["du_max"] if ctrl["du_max"] is not None else space["du_max"][2]
    values = {"du_max": du_max}
    values.update((k, v) for k, v in law.tuning.defaults(ctrl).items() if k in space)
    return {k: float(min(max(v, space[k][1]), space[k][2])) for k, v in values.items()}


def penalty(config):
    """The objective value of a seed whose case failed: ``max_error`` (output units)."""
    return float(config["max_error"])


def evaluate(case_name, config, params, seeds):
    """The per-seed RMS tracking errors of ``case_name`` with the search values ``params``
    (a failed seed gives :func:`penalty`)."""
    from .schema import validate
    from .simulate import run

    cfg = copy.deepcopy(config)
    cfg["cases"] = [case_name]
    cfg["progress"] = False
    overrides = {**cfg["controller"].get("case_overrides", {})}
    overrides[case_name] = overrides_of(case_name, params)
    cfg["controller"] = {**cfg["controller"], "case_overrides": overrides}
    values = []
    for seed in seeds:
        cfg["seed"] = int(seed)
        case = run(validate(cfg)).case_results[0]
        rms = case.metrics.get("rms_tracking_error", float("nan"))
        ok = case.status == "complete" and np.isfinite(rms)
        values.append(float(rms) if ok else penalty(cfg))
    return values


def _suggest(trial, space):
    return {name: trial.suggest_float(name, low, high, log=scale == "log")
            for name, (scale, low, high) in space.items()}  # fmt: skip


def _quiet():
    """Optuna's own logging off (msev prints its summary), and no warning that heartbeats are
    an experimental feature of Optuna 5."""
    import warnings

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def _storage(url):
    """The RDB storage of ``url``, with heartbeats: the trials of a killed process are marked
    failed when the study is next used, so that a resumed study does not count them."""
    import optuna

    _quiet()
    return optuna.storages.RDBStorage(url, heartbeat_interval=10, grace_period=30)


def _complete(study):
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def _worker(case_name, config, seeds, n_trials, url, worker):
    """One process of a parallel study: ``n_trials`` trials."""
    import optuna

    _quiet()
    _, space = _space(case_name)
    sampler = optuna.samplers.TPESampler(seed=worker)
    study = optuna.load_study(study_name=case_name, storage=_storage(url), sampler=sampler)

    def objective(trial):
        values = evaluate(case_name, config, _suggest(trial, space), seeds)
        trial.set_user_attr("per_seed", values)
        return float(np.mean(values))

    study.optimize(objective, n_trials=n_trials, catch=())
    return worker


class TuneResult(dict):
    """What :func:`tune` found for one case: ``case``, ``trials``, ``default`` (the untuned
    objective), ``best`` (the best objective), ``params`` (its search values) and ``overrides``
    (its ``controller.case_overrides`` entry)."""


def tune(case_name, config, *, trials=40, seeds=range(5), jobs=2, storage, progress=False):
    """Tune one case with TPE; return a :class:`TuneResult`.

    Parameters
    ----------
    case_name : str
        A registered case with something to tune (:func:`search_space`).
    config : dict
        A validated configuration: the experiment the weights are tuned for.
    trials : int
        The budget: trials of the study, the untuned default included (the same for every case).
    seeds : iterable of int
        The training seeds; the objective is the mean RMS tracking error over them.
    jobs : int
        Worker processes; the trials run in parallel.
    storage : str
        An Optuna storage URL, e.g. ``sqlite:///runs/tune/study.db``. The study of a case is named
        after it; tuning again with the same storage resumes it.
    progress : bool
        Print a line per completed trial on stderr.
    """
    import sys

    import optuna

    _quiet()
    _space(case_name)
    seeds = [int(s) for s in seeds]
    study = optuna.create_study(study_name=case_name, storage=_storage(storage),
                                load_if_exists=True, direction="minimize")  # fmt: skip
    optuna.storages.fail_stale_trials(study)
    if not any(t.user_attrs.get("default") for t in study.get_trials(deepcopy=False)):
        study.enqueue_trial(default_params(case_name, config), user_attrs={"default": True})
    start = time.perf_counter()
    remaining = trials - len(_complete(study))
    workers = max(1, min(int(jobs), remaining))
    if remaining > 0 and workers == 1:  # in this process: no worker to start
        _worker(case_name, config, seeds, remaining, storage, 0)
    elif remaining > 0:
        shares = [remaining // workers + (w < remaining % workers) for w in range(workers)]
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_worker, case_name, config, seeds, n, storage, w)
                       for w, n in enumerate(shares)]  # fmt: skip
            seen = 0
            while not all(f.done() for f in futures):
                time.sleep(0.5)
                n = len(_complete(study))
                if progress and n != seen:
                    print(f"msev tune {case_name}: {n}/{trials} trials", file=sys.stderr)
                    seen = n
            for f in futures:
                f.result()
    done = _complete(study)
    default = next(t for t in done if t.user_attrs.get("default"))
    best = min(done, key=lambda t: t.value)
    return TuneResult(
        case=case_name, trials=len(done), default=float(default.value), best=float(best.value),
        params=dict(best.params), overrides=overrides_of(case_name, best.params),
        seconds=time.perf_counter() - start,
    )  # fmt: skip


def preset_text(base, results, header):
    """A ``controller`` preset: the ``base`` preset's keys, with the tuned cases'
    ``case_overrides``, as YAML text with ``header`` as its comment."""
    import yaml

    preset = {k: v for k, v in base.items() if k != "case_overrides"}
    overrides = {**base.get("case_overrides", {})}
    for result in results:
        overrides[result["case"]] = result["overrides"]
    preset["case_overrides"] = overrides
    lines = "".join(f"# {line}\n".replace("# \n", "#\n") for line in header.splitlines())
    return lines + yaml.safe_dump(preset, sort_keys=False)
