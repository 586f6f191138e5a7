"""``msev run --help``: every config group with its meaning and options, then the top-level keys.

The meanings live here, once: :data:`GROUPS` and :data:`KEYS`. ``docs/config.md`` shows the same
text (:func:`markdown`; a test checks that the page matches). The defaults and the options are
read from the configuration itself, so they cannot go stale. The whole configuration is still
there: ``msev run --cfg job``.
"""

from __future__ import annotations

import sys
import textwrap
from importlib.resources import files

from .compose import CONFIG_MODULE

__all__ = ["GROUPS", "KEYS", "markdown", "text"]

#: config group -> its meaning (one line)
GROUPS = {
    "plant": "the plant: the 6-DOF aircraft, or a known linear ARMAX test plant",
    "model": "the ARMAX model identified online by eq. (12): order n, covariance, residuals",
    "controller": "the weights of every control law (a preset; docs/tuning.md)",
    "trajectory": "the reference trajectory in the X-Z plane (aircraft)",
    "nominal": "the nominal control's search, eq. (31) (aircraft)",
    "disturbance": "air turbulence: none, eq. (35), Dryden or von Karman (aircraft)",
    "scenario": "events on the true plant during the run: a payload drop, a damaged elevator",
    "experiment": "a prepared sweep: +experiment=paper (figs 3-17), compare (all controllers)",
    "hydra/launcher": "where the jobs of -m run: here, on every core, SLURM, or Ray",
}

#: top-level key -> its meaning (one line); sections list their most used keys
KEYS = {
    "T": "sampling period [s]",
    "samples": "number of samples K (null: the trajectory's or the plant's)",
    "seed": "integer seed; every random stream derives from it",
    "cases": "the controllers (one noise for all)",
    "horizon": "N, the prediction horizon of the nominal control, eq. (31)",
    "truth": "the plant the loop flies (null: the model with `mismatch`)",
    "noise.var": "variance of the white measurement noise on the output",
    "max_error": "|tracking error| beyond which a case stops as diverged",
    "mismatch.mass_scale": "the true aircraft's mass and inertias, times the model's",
    "mismatch.mass_rate": "the true aircraft's mass rate [kg/s] (fuel burn)",
    "mismatch.altitude_offset": "the true aircraft starts this far above the trajectory [m]",
    "plant.actuator": "the elevator's actuator (aircraft): ideal, servo, or a mapping",
    "model.order": "the ARMAX order n",
    "model.integral": "none (the paper's ARMAX model) or constant: integral action",
    "controller.du_max": "bound on the correction |du|, one for every case",
    "controller.state_estimate": "predicted (eq. 3a) or current: the laws' information",
    "progress": "progress bars on a terminal",
    "cache_dir": "where the nominal control and the prior model are cached",
    "resume": "skip a job whose directory already holds a complete log",
    "overwrite": "let a run replace the logs of its directory (else refused)",
    "log": "full, or light: the metrics and the series of the figures",
    "montecarlo.seeds": "N seeds from `seed` on in one job, on warm workers",
    "montecarlo.jobs": "worker processes of montecarlo.seeds (-1: every core)",
    "montecarlo.backend": "fork (workers on this machine) or ray (Ray tasks, a cluster)",
    "montecarlo.ray_address": "backend=ray: the cluster (null: RAY_ADDRESS, else a local one)",
}

HIDDEN_OPTIONS = {"controller": {"laws"}}  # sub-groups, not options

#: the launchers of hydra/launcher: Hydra's, its plugins' and msev's own (conf/hydra/launcher)
LAUNCHERS = ("basic", "joblib", "submitit_local", "submitit_slurm", "slurm", "ray", "ray_local")


def _options(group):
    root = files(CONFIG_MODULE) / group
    hidden = HIDDEN_OPTIONS.get(group, set())
    names = sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))
    return [n for n in names if n not in hidden]


def _defaults():
    """(the default option of each group, the composed default configuration)."""
    from omegaconf import OmegaConf

    root = files(CONFIG_MODULE)
    primary = OmegaConf.create((root / "config.yaml").read_text(encoding="utf-8"))
    choices = {}
    for entry in primary.get("defaults", []):
        if isinstance(entry, str):
            continue
        for key, value in entry.items():
            choices[str(key).replace("override ", "")] = value
    from .compose import compose_config

    return choices, compose_config([])


def _get(cfg, key):
    node = cfg
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def _default_text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(map(str, value)) + "]"
    return "null" if value is None else str(value)


def text():
    """The help of ``msev run``, at most about 60 lines."""
    choices, cfg = _defaults()
    hydra_choices = {"hydra/launcher": "basic"}
    lines = [
        "msev run: simulate the modified MSEV self-tuning controller (Fig. 1 of Miskovic et al.)",
        "and the controllers it is compared with; write runs/<timestamp>/log.h5.",
        "",
        "usage: msev run [-m] [GROUP=OPTION ...] [KEY=VALUE ...]",
        "",
        "config groups (GROUP=OPTION; * the default):",
    ]
    for group, meaning in GROUPS.items():
        if group.startswith("hydra/"):
            options = list(LAUNCHERS)
            default = hydra_choices[group]
        else:
            options, default = _options(group), choices.get(group)
        shown = " ".join(f"{o}*" if o == default else o for o in options)
        lines.append(f"  {group:<15}{meaning}")
        lines += textwrap.wrap(shown, 100, initial_indent=" " * 19, subsequent_indent=" " * 19)
    lines += ["", "keys (KEY=VALUE; the default in brackets):"]
    for key, meaning in KEYS.items():
        default = _default_text(_get(cfg, key))
        lines.append(f"  {key:<26}{meaning} [{default}]")
    lines += [
        "",
        "examples:",
        "  msev run horizon=4 noise.var=50          msev run -m horizon=2,4,20 model.order=2,3,4",
        "  msev run \"cases=[adaptive,lqg,pid]\"      msev run -m hydra/launcher=joblib seed='range(0,20)'",
        "  msev run plant=armax model.order=2       msev run -m +experiment=paper",
        "  msev run montecarlo.seeds=1000 log=light",
        "then: msev report runs/<timestamp>. Every key: msev run --cfg job; docs/config.md.",
        "Hydra's own flags: msev run --hydra-help.",
    ]
    return "\n".join(lines)


def markdown():
    """The groups and keys as the Markdown tables of ``docs/config.md``."""
    choices, cfg = _defaults()
    lines = ["| group | meaning | options (default first) |", "|---|---|---|"]
    for group, meaning in GROUPS.items():
        if group.startswith("hydra/"):
            options = list(LAUNCHERS)
            default = "basic"
        else:
            options, default = _options(group), choices.get(group)
        ordered = (
            [default] + [o for o in options if o != default] if default in options else options
        )
        lines.append(f"| `{group}` | {meaning} | {', '.join(f'`{o}`' for o in ordered)} |")
    lines += ["", "| key | meaning | default |", "|---|---|---|"]
    for key, meaning in KEYS.items():
        lines.append(f"| `{key}` | {meaning} | `{_default_text(_get(cfg, key))}` |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover - python -m msev_cli.cli.help [--markdown]
    print(markdown() if "--markdown" in sys.argv else text())
