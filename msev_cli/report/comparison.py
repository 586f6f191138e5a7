"""The comparison of controllers: every case of a set of runs that differ only in their seed.

For the runs of ``msev run -m +experiment=compare`` (every controller, tuned, on the held-out
seeds), or any run or seed sweep with two cases or more:

- :func:`comparison_table`: per case, over the seeds, the mean ± 95 % CI of the RMS tracking error,
  the RMS correction and its rate, the saturation, the number and percentage of steps whose Δu was
  limited (clipped at the case's bound, ``controller.du_max`` or its ``case_overrides`` entry), the
  bias and the evaluation cost J (:mod:`msev_cli.metrics`), the loop's health (the steps with
  the frozen-time closed loop unstable, with B̂ non-minimum-phase, the parameter and model
  errors); the failures; and the controller's wall time per step (``step_seconds``);
- :func:`~msev_cli.report.paired.paired_table` (in :mod:`.paired`): every law against the
  adaptive MSEV case, seed by seed;
- the figures, in :mod:`.comparison_figures`: the Pareto plane of every law's held-out point and
  tuning front, the distribution over the seeds and the traces of one seed.

Failed cases count as failures, not as numbers: their metrics are left out of the means.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .log_values import case_metric_values, metric_unit, unit_label
from .sweep_aggregation import _pm, ci95

__all__ = ["comparable", "comparison_table", "csv_frame", "headers", "is_open_loop"]

#: Metrics of the comparison: column -> (label, units key)
COLUMNS = {
    "rms_tracking_error": ("RMS tracking error", "output"),
    "rms_correction": ("RMS correction", "input"),
    "rms_correction_rate": ("RMS Δu rate", "input"),
    "saturation_pct": ("saturation", "%"),
    "du_clips": ("steps with Δu clipped", "steps"),
    "du_clip_pct": ("Δu limited", "%"),
    "tracking_bias": ("bias", "output"),
    "evaluation_cost": ("J", "output²"),
    "unstable_pct": ("closed loop unstable", "%"),
    "nmp_pct": ("B̂ NMP", "%"),
    "parameter_error": ("parameter error", "1"),
    "model_error": ("model error", "1"),
    "recovery_time": ("recovery time", "s"),
    "peak_error_after_event": ("peak |e| after the event", "output"),
}

#: The columns of the loop's health (issue 22 §5) and of the recovery after a scenario's events
#: (issue 22 §3), left out where no case has a value (a run without events, the aircraft's
#: parameter error, JSBSim's model error). A recovery time is inf for a seed that never recovered, and so is then the
#: mean over the seeds.
HEALTH = ("unstable_pct", "nmp_pct", "parameter_error", "model_error", "recovery_time",
          "peak_error_after_event")  # fmt: skip


def _records(runs):
    """(seed, case, status, failed_step, metrics, step_seconds) of every case of every log."""
    out = []
    for log in runs:
        if not log.readable:
            continue
        seed = log.config.get("seed")
        for case in log.cases:
            attrs = log.group_attrs.get(f"cases/{case}", {})
            out.append({
                "run": log, "seed": seed, "case": case,
                "status": str(attrs.get("status", "unknown")),
                "failed_step": int(attrs.get("failed_step", -1)),
                "step_us": 1e6 * float(attrs.get("step_seconds", np.nan)),
                **case_metric_values(log, case),
            })  # fmt: skip
    return out


def is_open_loop(log, case):
    """Whether ``case`` of ``log`` applied no correction: its logged Δu is zero at every step
    (the ``open_loop`` case, or any law that never acted); by its name when Δu is not stored."""
    du = log.case(case).get("du")
    if du is None:
        return case == "open_loop"
    du = np.asarray(du, dtype=float)
    return bool(du.size) and bool(np.all(du[np.isfinite(du)] == 0.0))


def _cases(runs):
    order = []
    for run in runs:
        if run.readable:
            order += [c for c in run.cases if c not in order]
    return order


def comparable(runs, jobs=None):
    """Whether ``runs`` compare controllers: two cases or more, and (for several runs) no factor
    of the jobs table varies but the seed."""
    from .sweep_factors import varying_factors

    readable = [r for r in runs if r.readable]
    if not readable or len(_cases(readable)) < 2:
        return False
    return jobs is None or not varying_factors(jobs)


def headers(units) -> dict:
    """The headers of :func:`comparison_table`'s ``display`` with their units, for its Markdown
    and LaTeX files: column -> ``"RMS tracking error [m]"``, ``"J [m²]"``, ``"step [µs]"``."""
    out = {col: _label(units, col) for col in COLUMNS}
    out["step_us"] = "step [µs]"
    return out


#: Significant digits of the numbers of a comparison's CSV file: the seeds' spread is a few
#: percent, so a fifth digit is noise.
CSV_DIGITS = 4


def _significant(values, digits=CSV_DIGITS):
    values = np.asarray(values, dtype=float)
    out = values.copy()
    nonzero = np.isfinite(values) & (values != 0)
    places = digits - 1 - np.floor(np.log10(np.abs(values[nonzero]))).astype(int)
    out[nonzero] = [round(v, int(p)) for v, p in zip(values[nonzero], places, strict=True)]
    return out


def csv_frame(frame, units, labels=None):
    """``frame`` as a comparison's CSV file holds it: every float to :data:`CSV_DIGITS`
    significant digits, a CI half-width (``<metric>.ci95``) below 1e-9 of its mean (round-off: a
    case that ignores the seed) as 0, and the columns with the units of their metric appended:
    ``rms_tracking_error.mean`` -> ``rms_tracking_error.mean [m]``, ``evaluation_cost.ci95`` ->
    ``evaluation_cost.ci95 [m²]``, ``step_us`` -> ``step_us [µs]``; columns of no metric (counts,
    p-values) as they are. ``labels``: metric -> (label, units key), default :data:`COLUMNS`."""
    frame = frame.copy()
    for col in frame.columns:
        if frame[col].dtype.kind != "f":
            continue
        values = frame[col].to_numpy(float)
        if str(col).endswith(".ci95"):
            mean = frame.get(str(col)[: -len(".ci95")] + ".mean")
            if mean is not None:
                values = np.where(values <= 1e-9 * np.abs(mean.to_numpy(float)), 0.0, values)
        frame[col] = _significant(values)
    keys = {m: key for m, (_, key) in (labels or COLUMNS).items()}
    keys["step_us"] = "µs"
    out = {}
    for col in frame.columns:
        metric, _, stat = str(col).partition(".")
        unit_key = keys.get(metric)
        if unit_key is None or stat.endswith("_p") or stat.endswith("_holm") or stat in (
                "wins", "ties", "losses"):  # fmt: skip
            continue
        out[col] = f"{col} {unit_label(metric_unit(units, unit_key))}"
    return frame.rename(columns=out)


def comparison_table(runs):
    """Per case: seeds, failures and the mean ± 95 % CI of :data:`COLUMNS` over the seeds whose
    case completed, and the wall time per step.

    Returns
    -------
    (numeric, display) : (DataFrame, DataFrame)
        Indexed by case, sorted by the mean evaluation cost J (the least first; a case without
        one, such as a case that failed on every seed, last). ``numeric`` has ``seeds``, ``failed``,
        ``failed_steps`` and ``<metric>.mean`` / ``<metric>.ci95`` and ``step_us``; ``display``
        the same with one ``mean ± ci`` cell per metric. A metric of :data:`HEALTH` that no
        case has (the parameter error on an aircraft) is left out of both.
    """
    records = _records(runs)
    numeric, display = [], []
    for case in _cases(runs):
        rows = [r for r in records if r["case"] == case]
        ok = [r for r in rows if r["status"] == "complete"]
        failed = [r for r in rows if r["status"] != "complete"]
        steps = " ".join(str(r["failed_step"]) for r in failed)
        num = {"case": case, "seeds": len(rows), "failed": len(failed), "failed_steps": steps}
        shown = {"case": case, "seeds": len(rows), "failed": len(failed)}
        for col in COLUMNS:
            values = np.array([r.get(col, np.nan) for r in ok], dtype=float)
            mean = float(np.nanmean(values)) if (~np.isnan(values)).any() else np.nan
            ci = ci95(values) if np.isfinite(mean) else np.nan  # inf: a seed never recovered
            num[f"{col}.mean"], num[f"{col}.ci95"] = mean, ci
            shown[col] = _pm(mean, num[f"{col}.ci95"])
        step = np.array([r["step_us"] for r in rows], dtype=float)
        num["step_us"] = float(np.nanmean(step)) if np.isfinite(step).any() else np.nan
        shown["step_us"] = "" if not np.isfinite(num["step_us"]) else f"{num['step_us']:.3g}"
        if failed:
            shown["failed"] = f"{len(failed)} (steps {steps})"
        numeric.append(num)
        display.append(shown)
    numeric = pd.DataFrame(numeric).set_index("case")
    display = pd.DataFrame(display).set_index("case")
    # the loop's health where no case has it (the parameter error on an aircraft, old logs)
    empty = [c for c in HEALTH if numeric[f"{c}.mean"].isna().all()]
    numeric = numeric.drop(columns=[f"{c}.{s}" for c in empty for s in ("mean", "ci95")])
    display = display.drop(columns=empty)
    order = numeric.sort_values("evaluation_cost.mean", na_position="last", kind="stable").index
    return numeric.loc[order], display.loc[order]


def _label(units, key):
    label, unit_key = COLUMNS[key] if key in COLUMNS else (key, key)
    return f"{label} {unit_label(metric_unit(units, unit_key))}"
