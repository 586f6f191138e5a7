"""The preset that ``msev tune --preset`` writes, and how it is told from a shipped one.

:func:`preset_text` turns the chosen points of several cases (:func:`msev_cli.tune.pool`'s dicts)
into a ``controller`` preset that ``msev run controller=<name>`` takes: the base preset's keys, a
``case_overrides`` entry per tuned case, and every case's front (``controller.front``), under a
header whose first line is :data:`PRESET_MARKER`. :func:`written_by_tune` reads that line back:
``msev tune --preset`` overwrites (with ``--force``) only a preset that it wrote, never a shipped
one (docs/tuning.md).
"""

from __future__ import annotations

from . import tune_front

__all__ = ["FRONT_COMMENT", "PRESET_MARKER", "TUNED_KEYS", "preset_text", "written_by_tune"]

#: The first line of every preset that :func:`preset_text` writes, and of no shipped one: how
#: ``msev tune --preset`` tells a preset it wrote (overwritten with ``--force``) from a shipped one
#: (never overwritten).
PRESET_MARKER = "# Tuned by: msev tune"

#: The keys of the ``controller`` section that a tuning writes (:func:`preset_text`): the tuned
#: cases' ``case_overrides`` entries and their fronts. Neither is part of a study's identity
#: (:func:`msev_cli.tune.experiment`): a trial sets its own case's entry and runs that case alone,
#: and no run reads a front.
TUNED_KEYS = ("case_overrides", "front")


def written_by_tune(path):
    """Whether the file ``path`` is a preset that :func:`preset_text` wrote (its first line is
    :data:`PRESET_MARKER`); no shipped preset is."""
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().startswith(PRESET_MARKER)
    except (OSError, UnicodeDecodeError):
        return False


#: The comment above ``front:`` in a preset that :func:`preset_text` writes.
FRONT_COMMENT = (
    "# front: per tuned case, its Pareto set (the feasible non-dominated trials, pooled over the\n"
    "# sampler seeds), one row per point: [rms_e, rms_du, J, sampler_seed, trial] = the means over\n"
    "# the training seeds of the RMS tracking error and of the RMS correction, the mean evaluation\n"
    "# cost J, and the study's sampler seed and trial number; 4 significant digits. The case's\n"
    "# weights above are its row of least J (an empty list: no feasible trial, untuned weights\n"
    "# kept). Not read by any run (docs/tuning.md)."
)


def preset_text(base, choices, header):
    """A ``controller`` preset: the ``base`` preset's keys, with the tuned cases'
    ``case_overrides`` and their fronts (``front``), as YAML text with :data:`PRESET_MARKER` and
    ``header`` as its comment.

    ``choices`` are :func:`pool`'s dicts; a case without a chosen point (no feasible trial)
    keeps the ``base``'s settings and gets an empty front.
    """
    import yaml

    if not header.startswith(PRESET_MARKER[2:]):
        header = f"{PRESET_MARKER[2:]}\n{header}"

    preset = {k: v for k, v in base.items() if k not in TUNED_KEYS}
    overrides = {**base.get("case_overrides", {})}
    fronts = {**(base.get("front") or {})}
    for choice in choices:
        if choice["overrides"] is not None:
            overrides[choice["case"]] = choice["overrides"]
        fronts[choice["case"]] = [
            tune_front.front_row(p["rms_e"], p["rms_du"], p["J"], p["sampler_seed"], p["trial"])
            for p in choice["front"]
        ]
    preset["case_overrides"] = overrides
    lines = "".join(f"# {line}\n".replace("# \n", "#\n") for line in header.splitlines())
    text = yaml.safe_dump(preset, sort_keys=False, default_flow_style=None)
    front = yaml.safe_dump({"front": fronts}, sort_keys=False, default_flow_style=None)
    return lines + text + FRONT_COMMENT + "\n" + front
