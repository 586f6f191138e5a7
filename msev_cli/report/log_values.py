"""Values read out of one log for the figures and tables: config keys, the disturbance, the model
order of a case's Θ̂, the metrics of a case, the sample time, the plant flown, and how a unit is
written (:func:`unit_text`: the one place that decides how a dimensionless unit reads).

Nothing here knows the case names: a case is whatever the log lists (:attr:`RunLog.cases`), and a
value that a case did not log (a model-free law has no ``theta`` and no ``time_constant``) is None
or NaN, never an error.
"""

from __future__ import annotations

import math

import numpy as np

from ..metrics import CASE_METRICS, EVENT_MEASURES, case_metrics, time_constant_agreement

__all__ = [
    "COUNTS",
    "DIMENSIONLESS",
    "METRICS",
    "NOT_SWEPT",
    "PIVOTED",
    "case_metric_values",
    "clip_summary",
    "case_units",
    "config_get",
    "metric_unit",
    "disturbance_kind",
    "du_bound",
    "event_samples",
    "has_nominal",
    "input_symbol",
    "mixed_plants",
    "model_order",
    "nominal_horizon",
    "output_is_z",
    "plant_identity",
    "sample_time",
    "shorten",
    "unit_label",
    "unit_text",
    "with_unit",
]

DIMENSIONLESS = "-"
"""How the report writes the unit of a dimensionless quantity (logged as ``1``): always in brackets,
``[-]``, on an axis (``tracking error [-]``), after a value (``±0.04 [-]``) and in the summary."""

#: Spellings of "no unit" that logs and older code use: the log's ``1``, none, and the ways the
#: report wrote it before (issue 23: "-", "[1]", nothing and "[-]" on one JSBSim report).
_NO_UNIT = {None, "", "1", "-", "[-]", "[1]", "–", "dimensionless"}


#: The columns the terminal summaries (``msev report``'s and ``msev run``'s) fit in.
WIDTH = 100


def shorten(text, width=WIDTH) -> str:
    """``text`` within ``width`` characters, cut at its last space before that with ``…``, so
    that no word or number is cut (the logs and the page have it whole)."""
    text = str(text)
    if len(text) <= width:
        return text
    cut = text.rfind(" ", 0, width - 1)
    return text[: cut if cut > 0 else width - 1].rstrip(" ,") + " …"


def unit_text(units) -> str:
    """The unit as the report writes it: ``"m"``, ``"rad"``, ``"%"``; :data:`DIMENSIONLESS` for a
    dimensionless one (``1``, none, ``-``, ``[1]``, ...)."""
    text = None if units is None else str(units).strip()
    return DIMENSIONLESS if text in _NO_UNIT else text


def decimals(half_width):
    """Decimals that show ``half_width`` to two significant digits."""
    return max(0, 1 - math.floor(math.log10(half_width)))


def fixed(value, places):
    """``value`` to ``places`` decimals, without the sign of a negative zero (``-0.0``)."""
    text = f"{value:.{places}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def unit_label(units) -> str:
    """The unit of an axis or a colour bar, in brackets: ``"[m]"``, ``"[-]"``."""
    return f"[{unit_text(units)}]"


def with_unit(value, units) -> str:
    """A value and its unit: ``"0.004 rad"``, ``"150.4 m"``, ``"0 %"``; ``"0.04 [-]"`` for a
    dimensionless one (a bare ``-`` after a number would read as a dash)."""
    unit = unit_text(units)
    return f"{value} [{unit}]" if unit == DIMENSIONLESS else f"{value} {unit}"


#: Metric columns of the tables: name -> (label, units key). ``"output"`` and ``"input"`` take the
#: units of the log's tracking error and input correction, ``"output²"`` the square of the former
#: (:func:`metric_unit`); others are literal units.
METRICS = {
    "rms_tracking_error": ("RMS tracking error", "output"),
    "max_tracking_error": ("maximum |tracking error|", "output"),
    "rms_correction": ("RMS input correction", "input"),
    "rms_correction_rate": ("RMS Δu rate, Δu(k) − Δu(k−1)", "input"),
    "saturation_pct": ("saturation", "%"),
    "du_clips": ("steps with Δu clipped at du_max", "steps"),
    "du_clip_pct": ("Δu clipped at du_max", "%"),
    "tracking_bias": ("bias, mean tracking error after the transient", "output"),
    "evaluation_cost": ("evaluation cost J", "output²"),
    "time_constant_agreement": ("time-constant agreement", "1"),
    "unstable_pct": ("frozen-time closed loop unstable (radius ≥ 1)", "%"),
    "nmp_pct": ("estimated B non-minimum-phase", "%"),
    "parameter_error": ("parameter error ‖Θ̂ − Θ‖/‖Θ‖ after the transient", "1"),
    "model_error": ("model error ‖ĥ − h‖/‖h‖ (20 Markov parameters) after the transient", "1"),
    "recovery_time": ("recovery time after the last event", "s"),
    "peak_error_after_event": ("peak |tracking error| after the first event", "output"),
}

#: Metrics that are counts of steps: tabulated beside their percentage, but neither pivoted nor
#: drawn over a sweep (``du_clip_pct`` is the same information, independent of the run's length).
COUNTS = ("du_clips",)

#: The metrics of the evaluation cost (issue 21 §2), of the adaptive loop's health (issue 22 §5)
#: and of the recovery after a scenario's events (issue 22 §3) that the tables show but a sweep
#: neither pivots nor draws: a sweep over N × n draws three figures per metric, and these would
#: add 24 to every sweep; its ``jobs`` and ``summary`` tables have them.
NOT_SWEPT = ("rms_correction_rate", "tracking_bias", "evaluation_cost", "unstable_pct",
             "nmp_pct", "parameter_error", "model_error", "recovery_time",
             "peak_error_after_event")  # fmt: skip

#: The metrics a sweep pivots over N × n and draws (:data:`METRICS` without :data:`COUNTS` and
#: :data:`NOT_SWEPT`).
PIVOTED = tuple(m for m in METRICS if m not in COUNTS and m not in NOT_SWEPT)


def metric_unit(units, key) -> str:
    """The unit of a metric's units key (:data:`METRICS`) for a log's ``units`` (``{"output":
    "m", "input": "rad"}``): ``"output"``/``"input"`` those units, ``"output²"`` the output's
    squared (``m²``; ``1`` for a dimensionless output), any other key itself."""
    if key == "output²":
        base = (units or {}).get("output", "m")
        return "1" if unit_text(base) == DIMENSIONLESS else f"{unit_text(base)}²"
    return (units or {}).get(key, key)


def case_units(logs) -> dict:
    """The units of the output and of the input correction, ``{"output": ..., "input": ...}``:
    those the logs give the cases' :data:`~msev_cli.log.UNIT_SOURCES` (the first found of
    each)."""
    from ..log import UNIT_SOURCES

    units = {}
    for log in logs:
        for case in log.cases:
            for key, path in UNIT_SOURCES.items():
                value = log.units.get(f"cases/{case}/{path}")
                if value is not None:
                    units.setdefault(key, str(value))
    return units


#: The input's symbol for a log written before msev recorded ``input_symbol``, by its plant kind:
#: the elevator of the aircraft kinds; Δu, the paper's generic input, for any other kind.
_OLD_INPUT_SYMBOLS = {"aircraft": r"$\delta_E$", "jsbsim": r"$\delta_E$"}

#: The plant kinds that fly an aircraft, whose output is Z (NED, down).
_AIRCRAFT_KINDS = frozenset(_OLD_INPUT_SYMBOLS)


def sample_time(log):
    """The sample time T of a log [s]: the config's ``T``; else the spacing of ``/time``; None
    when neither tells (then a figure has no axis in seconds)."""
    value = log.config.get("T")
    try:
        value = float(value)
    except (TypeError, ValueError):
        value = None
    if value is not None and np.isfinite(value) and value > 0:
        return value
    time = log.data.get("time")
    if time is not None and np.size(time) >= 2:
        step = float(np.median(np.diff(np.asarray(time, dtype=float).ravel())))
        if np.isfinite(step) and step > 0:
            return step
    return None


def output_is_z(log) -> bool:
    """Whether the log's output is the aircraft's Z (NED, down): a log with a nominal trajectory,
    or one of an aircraft kind. Its tracking error is then Z − Z_ref, negative above the
    reference, and its deflection Z − Z_nom likewise."""
    return has_nominal(log) or log.plant_kind in _AIRCRAFT_KINDS


def plant_identity(log) -> str:
    """The plant a log flew, as one short text: its kind (the root attribute ``plant_kind``), and
    the aircraft or model when the config names one (``plant.aircraft``, else ``plant.name``, when
    it differs from the kind): ``"jsbsim f16"``, ``"aircraft aerosonde"``, ``"armax"``."""
    section = log.config.get("plant")
    section = section if isinstance(section, dict) else {}
    kind = log.plant_kind or str(section.get("kind", "")) or "?"
    name = section.get("aircraft") or section.get("name")
    name = "" if name in (None, "") else str(name)
    return kind if not name or name == kind else f"{kind} {name}"


def mixed_plants(logs, width=91):
    """When the readable ``logs`` flew more than one plant (:func:`plant_identity`: the kind, the
    aircraft or model), one line that says which and in how many logs each, at most ``width``
    characters: ``"the logs mix 3 plants: jsbsim 737 (20 logs), jsbsim c172x (20), jsbsim f16
    (20)"``; None when they all flew one. (The report's tables and figures put them together.)"""
    counts = {}
    for log in logs:
        if log.readable:
            name = plant_identity(log)
            counts[name] = counts.get(name, 0) + 1
    if len(counts) < 2:
        return None
    items = [f"{name} ({n}{(' log' if n == 1 else ' logs') if i == 0 else ''})"
             for i, (name, n) in enumerate(sorted(counts.items()))]  # fmt: skip
    text = f"the logs mix {len(counts)} plants: " + ", ".join(items)
    if len(text) > width:
        cut = text.rfind(", ", 0, width - 2)
        text = text[:cut] + ", …"
    return text


def input_symbol(log) -> str:
    """The symbol of the plant's input (matplotlib mathtext, such as ``$\\delta_E$``): the log's
    root attribute ``input_symbol``; for a log written before msev recorded it, that of its plant
    kind (:attr:`~msev_cli.log.RunLog.plant_kind`) in :data:`_OLD_INPUT_SYMBOLS`."""
    symbol = log.attrs.get("input_symbol")
    if symbol is not None:
        return str(symbol)
    return _OLD_INPUT_SYMBOLS.get(log.plant_kind, r"$\Delta u$")


def event_samples(log) -> list:
    """The samples from which the scenario's events act (the column ``sample`` of the log's
    ``/scenario/events``, docs/log-format.md), distinct and increasing; empty for a run without
    events or a log written before msev recorded them."""
    table = log.data.get("scenario/events")
    columns = [
        str(c) for c in np.atleast_1d(log.group_attrs.get("scenario", {}).get("columns", []))
    ]
    if table is None or "sample" not in columns or np.size(table) == 0:
        return []
    column = np.asarray(table, dtype=float).reshape(-1, len(columns))[:, columns.index("sample")]
    return sorted({int(k) for k in column if np.isfinite(k)})


def config_get(config, key, default=None):
    """The value at a dotted ``key`` (``"model.order"``) of a nested config dict."""
    node = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def disturbance_kind(log) -> str:
    """``disturbance.kind`` of a log's config; ``"none"`` when there is no disturbance section."""
    section = log.config.get("disturbance")
    if isinstance(section, dict):
        return str(section.get("kind", "none"))
    return "none" if section in (None, "none") else str(section)


def nominal_horizon(log):
    """The horizon N of a log's ``/nominal`` (its ``horizon`` attribute, else the config's)."""
    value = log.group_attrs.get("nominal", {}).get("horizon", log.config.get("horizon"))
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


def has_nominal(log) -> bool:
    """Whether the log holds a nominal trajectory (``/nominal/x``): an aircraft's, of any plant
    kind that computes one. What a figure draws is decided by such data, not by the kind."""
    return "nominal/x" in log


def model_order(log, theta=None):
    """The ARMAX model order n of a log: the config's ``model.order``; with ``theta`` (a case's
    Θ̂, shape (K, 3n)) only when its width is 3n. From the width alone when the config has no
    order. None when neither tells (no order and no Θ̂, or a Θ̂ that is not 3n wide)."""
    n = config_get(log.config, "model.order")
    width = None if theta is None or np.ndim(theta) != 2 else int(np.shape(theta)[1])
    if theta is not None and width is None:
        return None
    if isinstance(n, int) and not isinstance(n, bool) and n > 0:
        return n if width is None or width == 3 * n else None
    if width is not None and width > 0 and width % 3 == 0:
        return width // 3
    return None


def _time_constant_agreement(log, name) -> float:
    """The time-constant agreement of case ``name``: the log's own ``/metrics`` value, or, for a
    log without it, :func:`msev_cli.metrics.time_constant_agreement` of the case's ARMAX time
    constants against the linearised model's. NaN when the log has neither history (a case that
    adapts no model, or a plant without a linearisation)."""
    stored = log.data.get(f"metrics/{name}/time_constant_agreement")
    if stored is not None:
        return _number(stored)
    tau_lin = log.data.get("linearization/time_constant")
    tau_hat = log.data.get(f"cases/{name}/time_constant")
    if tau_lin is None or tau_hat is None:
        return float("nan")
    m = min(np.size(tau_lin), np.size(tau_hat))
    return time_constant_agreement(np.asarray(tau_hat)[:m], np.asarray(tau_lin)[:m])


def _number(value) -> float:
    """A stored metric as a float; NaN when it is not a single number."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return float("nan")
    return float(array.reshape(-1)[0]) if array.size == 1 else float("nan")


def case_metric_values(log, name) -> dict:
    """The metrics of case ``name``, keyed as :data:`METRICS`: those stored under
    ``/metrics/<name>`` (saturation as a percentage), and the number and percentage of steps whose
    Δu was limited (the case's ``events_du_clips`` attribute; the percentage is the stored
    ``du_limited_fraction`` where the log has it). A metric the log does not store (a log written
    before it existed, or one without ``/metrics``) is computed from the case's arrays
    (:func:`msev_cli.metrics.case_metrics`, with the weights of the log's ``evaluation`` section,
    else :data:`msev_cli.metrics.EVALUATION`); the saturation and the health of the loop
    (``unstable_pct``, ``nmp_pct``, ``parameter_error``, ``model_error``) then stay unknown. NaN for a metric
    the case has not (the time-constant agreement and the loop's health of a model-free case, the
    clips of a log without the attribute). The recovery measures after a scenario's events are
    the case's attributes (none without events)."""
    stored = {k: _number(v) for k, v in log.group(f"metrics/{name}").items()}
    case = log.case(name)
    clips, steps = _clips_and_steps(log, name, case)
    missing = [m for m in CASE_METRICS if m not in stored and m != "saturation_fraction"]
    if missing and "tracking_error" in case and "du" in case:
        evaluation = log.config.get("evaluation")
        computed = case_metrics(case["tracking_error"], case["du"],
                                du_clips=None if np.isnan(clips) else clips,
                                evaluation=evaluation if isinstance(evaluation, dict) else None)  # fmt: skip
        stored.update({m: computed[m] for m in missing})
    limited = stored.get("du_limited_fraction", float("nan"))
    if not np.isfinite(limited):
        limited = clips / steps if steps else float("nan")
    return {
        "rms_tracking_error": stored.get("rms_tracking_error", float("nan")),
        "max_tracking_error": stored.get("max_tracking_error", float("nan")),
        "rms_correction": stored.get("rms_correction", float("nan")),
        "rms_correction_rate": stored.get("rms_correction_rate", float("nan")),
        "saturation_pct": 100.0 * stored.get("saturation_fraction", float("nan")),
        "du_clips": clips,
        "du_clip_pct": 100.0 * limited,
        "tracking_bias": stored.get("tracking_bias", float("nan")),
        "evaluation_cost": stored.get("evaluation_cost", float("nan")),
        "time_constant_agreement": _time_constant_agreement(log, name),
        "unstable_pct": 100.0 * stored.get("unstable_fraction", float("nan")),
        "nmp_pct": 100.0 * stored.get("nmp_fraction", float("nan")),
        "parameter_error": stored.get("parameter_error", float("nan")),
        "model_error": stored.get("model_error", float("nan")),
        **_event_measures(log, name),
    }


def _event_measures(log, name) -> dict:
    """The case's recovery measures after the scenario's events, its attributes
    ``recovery_time`` and ``peak_error_after_event`` (:func:`msev_cli.metrics.event_measures`;
    NaN where the log has no such attribute); none for a run without events (:func:`event_samples`),
    whose tables and sweeps have no such columns."""
    if not event_samples(log):
        return {}
    attrs = log.group_attrs.get(f"cases/{name}", {})
    return {key: _number(attrs.get(key, float("nan"))) for key in EVENT_MEASURES}


def _clips_and_steps(log, name, case):
    """``(clips, steps)``: the case's ``events_du_clips`` (NaN when the log has no count) and the
    number of steps it ran (its finite tracking-error samples)."""
    clips = log.group_attrs.get(f"cases/{name}", {}).get("events_du_clips")
    error = case.get("tracking_error")
    steps = 0 if error is None else int(np.isfinite(np.asarray(error, dtype=float)).sum())
    return (float("nan") if clips is None else float(clips)), steps


_NO_BOUND = object()


def du_bound(log, name):
    """The bound on |Δu| that case ``name`` ran with.

    Parameters
    ----------
    log : msev_cli.log.RunLog
    name : str
        A case of the log.

    Returns
    -------
    float or None
        ``controller.case_overrides.<name>.du_max`` when the config has that key (None in it
        meaning no bound), else ``controller.du_max``; None for no bound or no such key.
    """
    controller = log.config.get("controller")
    if not isinstance(controller, dict):
        return None
    own = (controller.get("case_overrides") or {}).get(name) or {}
    value = own.get("du_max", _NO_BOUND) if isinstance(own, dict) else _NO_BOUND
    if value is _NO_BOUND:
        value = controller.get("du_max")
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def clip_summary(log, name):
    """How often case ``name`` clipped its correction.

    Parameters
    ----------
    log : msev_cli.log.RunLog
    name : str

    Returns
    -------
    (bound, clips, steps) : (float or None, int or None, int)
        :func:`du_bound`; the number of steps whose Δu was clipped at it (the case's
        ``events_du_clips``; None when the log does not say); the number of steps run.
    """
    clips, steps = _clips_and_steps(log, name, log.case(name))
    return du_bound(log, name), (None if np.isnan(clips) else int(clips)), steps
