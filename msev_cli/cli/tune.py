"""``msev tune``: the weights of each named case by Optuna (see :mod:`msev_cli.tune`)."""

from __future__ import annotations

import argparse
import sys
from importlib.resources import files
from pathlib import Path

from ..errors import MsevError, UsageError
from ..validators import did_you_mean
from .compose import CONFIG_MODULE, ArgumentParser, checked_config, compose_config

__all__ = ["cmd_tune", "result_line", "tune_parser"]


def _seeds(text):
    """``"0-4"`` or ``"0,3,7"`` or ``"0-4,10"`` -> a list of ints."""
    out = []
    try:
        for part in text.split(","):
            first, _, last = part.partition("-")
            if last and int(first) > int(last):
                raise argparse.ArgumentTypeError(
                    f"{text!r}: the range {part} is reversed ({int(first)} > {int(last)}), so it "
                    f"holds no seed; write {int(last)}-{int(first)}"
                )
            out += list(range(int(first), int(last) + 1)) if last else [int(first)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: use 0-4 or 0,3,7") from None
    if not out or min(out) < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: seeds are integers >= 0")
    return out


def _estimator(text):
    """``"forgetting,max_trace"`` -> the estimator options that ``msev tune --estimator``
    searches (:func:`msev_cli.controllers.self_tuning.estimator_space` checks them)."""
    from ..controllers.self_tuning import estimator_space
    from ..errors import ConfigError

    options = [part.strip() for part in text.split(",") if part.strip()]
    try:
        estimator_space(options)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(f"{exc.value or text!r}: {exc.rule}") from None
    return options


def _estimator_help():
    """The help of ``--estimator``: the options, their search parameters and ranges, and the
    cases that take them, from their declarations."""
    from ..controllers.self_tuning import ESTIMATOR_SEARCH
    from ..tune import estimator_cases

    ranges = ", ".join(
        f"{option} ({param} {scale}-uniform in [{low:g}, {high:g}])"
        for option, (param, (scale, low, high)) in ESTIMATOR_SEARCH.items()
    )
    return (f"also search these options of the estimator (eq. 12), for each case that identifies "
            f"its model online ({', '.join(estimator_cases())}; mv has nothing else to tune): "
            f"{ranges}, where forgetting_gap = 1 - lambda (the forgetting factor), max_trace "
            f"bounds the covariance's trace and reset_trace resets the covariance to p0*I below "
            f"it. Opt-in: another study than without it, and the preset's case_overrides hold the "
            f"case's estimator: {{...}}")  # fmt: skip


def tune_parser():
    parser = ArgumentParser(
        prog="msev tune",
        description=(
            "Tune the weights of each CASE with Optuna's multi-objective TPE sampler, with the "
            "same budget for every case: TRIALS trials (the untuned default first) on the same "
            "training SEEDS, for each sampler seed. Each trial's objectives are the mean RMS "
            "tracking error and the mean RMS correction du over the seeds (a failed seed counts "
            "as max_error and du_max); it is feasible when du is limited on at most 5 % of the "
            "steps of every seed and no seed failed. A case's front is its feasible "
            "non-dominated trials; its chosen point the front's of least J (the configuration's "
            "evaluation cost). Trials run in parallel; the studies are stored in --storage "
            "(SQLite, or a journal file that processes on several machines share), one per "
            "experiment (case, plant, configuration, seeds, sampler seed), so a stopped tuning "
            "resumes when the same experiment is run again, and processes that run the same one "
            "share its study and budget. KEY=VALUE overrides set the experiment, as for msev "
            "run. With --estimator, the cases that identify their model online also search the "
            "estimator's tracking options; opt-in, so a default tuning keeps its studies. See "
            "docs/tuning.md."
        ),
        epilog=(
            "examples:\n  msev tune adaptive fixed --trials 40 --seeds 0-4\n"
            "  msev tune pid plant=armax --preset armax_tuned\n"
            "  msev tune lqg --sampler-seed 0,1,2   # three studies, the spread of tuning\n"
            "  msev tune adaptive --storage /shared/tune.journal   # on each machine\n"
            "  msev tune adaptive mv --estimator forgetting,max_trace   # the estimator too\n"
            "  msev run controller=armax_tuned plant=armax"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("args", nargs="+", metavar="CASE|KEY=VALUE",
                        help="cases to tune, and overrides of the experiment")  # fmt: skip
    parser.add_argument(
        "--trials", type=int, default=40, help="trials per case and sampler seed (default 40)"
    )
    parser.add_argument("--seeds", type=_seeds, default=list(range(5)),
                        help="training seeds, e.g. 0-4 (default) or 0,3,7")  # fmt: skip
    parser.add_argument("--sampler-seed", type=_seeds, default=[0], metavar="S[,S...]",
                        help="the sampler's seeds, each a study of its own with the whole budget "
                        "(default 0); the fronts are pooled, and the result line gives the "
                        "spread of the chosen J across them")  # fmt: skip
    parser.add_argument("--estimator", type=_estimator, default=[], metavar="OPTION[,OPTION...]",
                        help=_estimator_help())  # fmt: skip
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes (default: every core)")  # fmt: skip
    parser.add_argument("--storage", default="runs/tune/tune.db",
                        help="where the studies are: an SQLite file (*.db; default "
                        "runs/tune/tune.db), an Optuna RDB URL (postgresql://...), or a journal "
                        "file (*.journal, *.log) on a filesystem that the machines tuning one "
                        "study share")  # fmt: skip
    parser.add_argument("--preset", metavar="NAME",
                        help="write each case's chosen weights, and its front (controller.front), as "
                        "the controller preset NAME (conf/controller/NAME.yaml), for msev run "
                        "controller=NAME; a shipped preset is never overwritten")  # fmt: skip
    parser.add_argument("--preset-dir", metavar="DIR", type=Path,
                        help="write the preset into DIR/controller/ instead, for msev run "
                        "hydra.searchpath=[file://DIR] controller=NAME")  # fmt: skip
    parser.add_argument("--force", action="store_true",
                        help="overwrite an existing preset NAME (never a shipped one)")  # fmt: skip
    return parser


def _preset_path(opts):
    """Where ``--preset NAME`` writes, checked before any tuning: a MsevError when NAME is not a
    plain file name, when the file exists and ``--force`` is not given, or when it is a shipped
    preset. Shipped: a file of the package's own ``controller`` folder that msev tune did not write
    (:func:`msev_cli.tune_preset.written_by_tune`: no list to keep; one written by hand there
    counts as shipped too); in a ``--preset-dir``, no file is shipped."""
    import os
    import re

    from ..tune_preset import written_by_tune

    name = opts.preset
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_-]*", name):
        raise MsevError(f"--preset {name}: a preset is a plain name (letters, digits, _ and -)")
    package = Path(str(files(CONFIG_MODULE))) / "controller"
    folder = package if opts.preset_dir is None else opts.preset_dir / "controller"
    path = folder / f"{name}.yaml"
    if path.exists():
        if path.resolve().parent == package.resolve() and not written_by_tune(path):
            raise MsevError(f"--preset {name}: {path} is a shipped preset, never overwritten; "
                            "choose another NAME")  # fmt: skip
        if not opts.force:
            raise MsevError(f"--preset {name}: {path} exists; give --force to overwrite it")
    path.parent.mkdir(parents=True, exist_ok=True)
    if not os.access(path.parent, os.W_OK):
        raise MsevError(f"{path.parent}: not writable; give --preset-dir DIR")
    return path


def cmd_tune(args):
    from ..controllers import case_names
    from ..tune import pool, search_space, storage_spec, tune

    opts = tune_parser().parse_intermixed_args(args)
    cases = [a for a in opts.args if "=" not in a]
    overrides = [a for a in opts.args if "=" in a]
    if not cases:
        raise UsageError("tune: name at least one case to tune (msev tune --help)")
    for name in cases:
        if name not in case_names():
            hint = did_you_mean(name, case_names())
            raise UsageError(f"unknown case {name!r}; cases: {', '.join(case_names())}"
                             f"{'; ' + hint if hint else ''}")  # fmt: skip
    if opts.trials < 1:
        raise UsageError(f"invalid argument: --trials {opts.trials}: must be >= 1")
    for name in cases:  # each case's space, before any tuning: one line, exit status 2
        try:
            search_space(name, opts.estimator)
        except MsevError as exc:
            raise UsageError(str(exc)) from None
    storage = storage_spec(opts.storage)  # one line, exit status 2, for anything else
    config = checked_config(overrides)  # as msev run checks them: one line, exit status 2
    preset_path = _preset_path(opts) if opts.preset else None
    if "://" not in opts.storage:  # a file of ours: its folder made
        Path(opts.storage).parent.mkdir(parents=True, exist_ok=True)
    from ..parallel import cores

    jobs = opts.jobs or cores()
    choices = []
    for name in cases:
        results = [tune(name, config, trials=opts.trials, seeds=opts.seeds, jobs=jobs,
                        storage=storage, progress=sys.stderr.isatty(), sampler_seed=s,
                        estimator=opts.estimator) for s in opts.sampler_seed]  # fmt: skip
        choice = pool(results)
        choices.append(choice)
        print(result_line(choice, results, opts.storage))
    if preset_path is not None:
        from ..cache import atomic_write_text
        from ..tune_preset import preset_text

        base = {k: v for k, v in compose_config(overrides)["controller"].items()}
        studies = ", ".join(r for c in choices for r in c["studies"])
        header = (f"Tuned by: msev tune {' '.join(args)}\n"
                  f"Budget per case and sampler seed: {opts.trials} trials, training seeds "
                  f"{opts.seeds}, sampler seeds {opts.sampler_seed}; see docs/tuning.md.\n"
                  f"Each case's weights: the point of least J of its front (below).\n"
                  f"Studies in {opts.storage}: {studies}")  # fmt: skip
        atomic_write_text(preset_path, preset_text(base, choices, header))
        use = f"controller={opts.preset}"
        if opts.preset_dir is not None:
            use = f"hydra.searchpath=[file://{opts.preset_dir.resolve()}] {use}"
        print(f"msev: wrote {preset_path}; use it with msev run {use}")
    return 0


def _point_text(point):
    text = f"J {point['J']:.4g} (RMS e {point['rms_e']:.4g}, RMS du {point['rms_du']:.4g}"
    return text + ("" if point["feasible"] else ", infeasible") + ")"


def result_line(choice, results, storage):
    """The line ``msev tune`` prints for a case: the budget, its studies, the untuned point, the
    chosen one (or that no trial was feasible), each sampler seed's chosen point and the spread of
    their J, and the chosen weights."""
    first = results[0]
    studies = ", ".join(r["study"] for r in results)
    noun = "study" if len(results) == 1 else "studies"
    line = (f"{choice['case']:>10}: {first['trials']} trials on seeds {first['seeds']} of {noun} "
            f"{studies} in {storage}, sampler seeds {[r['sampler_seed'] for r in results]}; "
            f"untuned {_point_text(choice['default'])}")  # fmt: skip
    if choice["chosen"] is None:
        return (f"{line}; no feasible trial (du limited on more than 5 % of a seed's steps, a "
                "seed failed, or the law without a solution on more than 5 % of a seed's steps): "
                "its untuned settings kept")  # fmt: skip
    per_seed = "; ".join(
        f"sampler seed {s}: " + ("no feasible trial" if p is None else _point_text(p))
        for s, p in choice["per_sampler_seed"].items()
    )
    spread = choice["spread"]
    line += (f" -> tuned {_point_text(choice['chosen'])} (least J of a front of "
             f"{len(choice['front'])} points); {per_seed}; spread of J across sampler seeds "
             f"{spread['min']:.4g} to {spread['max']:.4g} (max/min {spread['ratio']:.3g}); "
             f"{choice['overrides']}")  # fmt: skip
    return line
