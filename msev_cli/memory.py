"""How much memory a run will need, estimated before it starts, and the guard against too much.

A run holds every case's per-step datasets in memory until it writes its log: the loop's own
(``y``, ``u_dev``, ``du``, ``tracking_error``), those its controller declares
(:class:`~msev_cli.controllers.base.Dataset`, e.g. Θ̂ of 3n columns), the plant's and the random
streams (:func:`sample_floats`, which the plant kind declares). :func:`estimate` adds them up in float64; :func:`check`
stops a configuration whose estimate exceeds :data:`FRACTION` of the memory available now (as
Linux reports it, ``MemAvailable``), with one line naming ``samples``. The schema calls it, so a
run or a sweep job too big for the machine stops before any work.
"""

from __future__ import annotations

import os

from .errors import ConfigError

__all__ = ["FRACTION", "available", "check", "estimate", "sample_floats"]

#: The share of the available memory that one run may plan to use.
FRACTION = 0.5


def sample_floats(kind) -> tuple:
    """``(per_case, per_run)``: the float64 values per sample that a plant of kind ``kind`` keeps
    for each case (its arrays and the random streams) and for the whole run (such as a nominal
    control), as the kind declares them (``SAMPLE_FLOATS`` of its module,
    :func:`msev_cli.plant.kind_module`; part of the protocol of :mod:`msev_cli.plant.loop`)."""
    from .plant import kind_module

    per_case, per_run = kind_module(kind).SAMPLE_FLOATS
    return int(per_case), int(per_run)


def estimate(config) -> int:
    """Bytes of the per-step arrays of a validated ``config`` (an estimate: within tens of %)."""
    from .controllers import case as resolve

    K, n = int(config["samples"]), int(config["model"]["order"])
    per_case, per_run = sample_floats(config["plant"].get("kind"))
    floats = per_run
    for name in config["cases"]:
        law, _ = resolve(name)
        floats += 4 + per_case + sum(_width(d.shape, n) for d in law.controller.datasets)
    return 8 * K * floats


def _width(shape, n):
    width = 1
    for dim in shape[1:]:
        width *= {"n": n, "3n": 3 * n}.get(dim, dim) if isinstance(dim, str) else int(dim)
    return width


def available() -> int | None:
    """Bytes of memory available now (``MemAvailable`` of /proc/meminfo), None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _gb(value):
    return f"{value / 2**30:.3g} GB"


def check(config) -> None:
    """Raise ConfigError naming ``samples`` when the run would need more than :data:`FRACTION`
    of the available memory."""
    need, free = estimate(config), available()
    if free is not None and need > FRACTION * free:
        raise ConfigError(
            "samples", config["samples"],
            f"the run would need about {_gb(need)} of memory, more than {FRACTION:.0%} of the "
            f"{_gb(free)} available; use fewer samples or cases",
        )  # fmt: skip
