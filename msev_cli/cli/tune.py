"""``msev tune``: the weights of each named case by Optuna (see :mod:`msev_cli.tune`)."""

from __future__ import annotations

import argparse
import sys
from importlib.resources import files
from pathlib import Path

from ..errors import MsevError, UsageError
from ..validators import did_you_mean
from .compose import CONFIG_MODULE, ArgumentParser, checked_config, compose_config

__all__ = ["cmd_tune", "tune_parser"]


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


def tune_parser():
    parser = ArgumentParser(
        prog="msev tune",
        description=(
            "Tune the weights of each CASE with Optuna's TPE sampler, with the same budget for "
            "every case: TRIALS trials (the untuned default first) on the same training SEEDS, "
            "each trial's objective the mean RMS tracking error over them (a diverged seed "
            "counts as max_error). Trials run in parallel; the studies are stored in SQLite "
            "(--storage), so a stopped tuning resumes when run again. KEY=VALUE overrides set the "
            "experiment, as for msev run. See docs/tuning.md."
        ),
        epilog=(
            "examples:\n  msev tune adaptive fixed --trials 40 --seeds 0-4\n"
            "  msev tune pid plant=armax --preset armax_tuned\n"
            "  msev run controller=armax_tuned plant=armax"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("args", nargs="+", metavar="CASE|KEY=VALUE",
                        help="cases to tune, and overrides of the experiment")  # fmt: skip
    parser.add_argument("--trials", type=int, default=40, help="trials per case (default 40)")
    parser.add_argument("--seeds", type=_seeds, default=list(range(5)),
                        help="training seeds, e.g. 0-4 (default) or 0,3,7")  # fmt: skip
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes (default: every core)")  # fmt: skip
    parser.add_argument("--storage", default="runs/tune/tune.db",
                        help="SQLite file of the studies (default runs/tune/tune.db)")  # fmt: skip
    parser.add_argument("--preset", metavar="NAME",
                        help="write the tuned weights as the controller preset NAME "
                        "(conf/controller/NAME.yaml), for msev run controller=NAME")  # fmt: skip
    parser.add_argument("--preset-dir", metavar="DIR", type=Path,
                        help="write the preset into DIR/controller/ instead, for msev run "
                        "hydra.searchpath=[file://DIR] controller=NAME")  # fmt: skip
    return parser


def cmd_tune(args):
    import os

    from ..controllers import case_names
    from ..tune import tune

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
    config = checked_config(overrides)  # as msev run checks them: one line, exit status 2
    preset_path = None
    if opts.preset:
        folder = Path(str(files(CONFIG_MODULE))) if opts.preset_dir is None else opts.preset_dir
        preset_path = folder / "controller" / f"{opts.preset}.yaml"
        preset_path.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(preset_path.parent, os.W_OK):
            raise MsevError(f"{preset_path.parent}: not writable; give --preset-dir DIR")
    storage = Path(opts.storage)
    storage.parent.mkdir(parents=True, exist_ok=True)
    from ..parallel import cores

    jobs = opts.jobs or cores()
    results = []
    for name in cases:
        result = tune(name, config, trials=opts.trials, seeds=opts.seeds, jobs=jobs,
                      storage=f"sqlite:///{storage}", progress=sys.stderr.isatty())  # fmt: skip
        results.append(result)
        gain = 100.0 * (1.0 - result["best"] / result["default"])
        print(f"{name:>10}: {result['trials']} trials, mean RMS tracking error "
              f"{result['default']:.4g} untuned -> {result['best']:.4g} tuned "
              f"({gain:+.1f} %); {result['overrides']}")  # fmt: skip
    if preset_path is not None:
        from ..tune import preset_text

        base = {k: v for k, v in compose_config(overrides)["controller"].items()}
        header = (f"Tuned by: msev tune {' '.join(args)}\n"
                  f"Budget per case: {opts.trials} trials, training seeds {opts.seeds}; see "
                  "docs/tuning.md.")  # fmt: skip
        preset_path.write_text(preset_text(base, results, header), encoding="utf-8")
        use = f"controller={opts.preset}"
        if opts.preset_dir is not None:
            use = f"hydra.searchpath=[file://{opts.preset_dir.resolve()}] {use}"
        print(f"msev: wrote {preset_path}; use it with msev run {use}")
    return 0
