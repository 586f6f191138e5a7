"""What ``msev run`` prints at the end: a short table of the run, or of the sweep.

A run: one line per case with its status, the RMS and maximum tracking error, the RMS correction,
the RMS Δu rate, the percentage of steps whose Δu was limited, the bias and the evaluation cost
J, with their units on the line under the header; then the health of each model-based case's
loop (:func:`health_summary`). A sweep: one row per job (up to
:data:`JOB_LINES` jobs) with a column per case, else per case the mean, smallest and largest RMS
tracking error over the jobs; then the failures. The text fits in :data:`WIDTH` columns: a table
too wide for it continues in a block of the next columns, and a long message is shortened at a
word, so that no number is ever cut and no case left out. The full numbers are in the logs and in
``msev report``. It is printed on stdout, always (the progress bars are what ``progress=false``
and a non-terminal silence)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MsevError
from ..report.log_values import WIDTH, case_units, metric_unit, shorten, unit_label

__all__ = ["JOB_LINES", "JobRow", "format_sweep", "health_summary", "run_summary",
           "sweep_summary"]  # fmt: skip

#: A sweep of more jobs than this is summarised per case instead of per job.
JOB_LINES = 20


def _value(log, case, name):
    value = log.data.get(f"metrics/{case}/{name}")
    return float(np.asarray(value).reshape(-1)[0]) if value is not None else float("nan")


def _num(value, digits=4):
    return "-" if not np.isfinite(value) else f"{value:.{digits}g}"


#: The run summary's metric columns: (header, units key, the log's metric); units keys as
#: :data:`msev_cli.report.log_values.METRICS`. ``limited`` is the percentage of the steps run whose
#: Δu was limited (``du_limited_fraction``; for an older log, ``events_du_clips`` / ``samples``).
RUN_COLUMNS = (
    ("RMS e", "output", "rms_tracking_error"),
    ("max |e|", "output", "max_tracking_error"),
    ("RMS Δu", "input", "rms_correction"),
    ("Δu rate", "input", "rms_correction_rate"),
    ("limited", "%", "du_limited_fraction"),
    ("bias", "output", "tracking_bias"),
    ("J", "output²", "evaluation_cost"),
)

#: Characters of each metric column of the run summary (a value of 4 significant digits, such as
#: ``0.003912`` or ``2.262e+04``, and a space).
_CELL = 10


def _limited_pct(log, case, samples):
    value = _value(log, case, "du_limited_fraction")
    if np.isfinite(value):
        return 100.0 * value
    clips = log.group_attrs.get(f"cases/{case}", {}).get("events_du_clips")
    return 100.0 * int(clips) / samples if clips is not None and samples else float("nan")


def run_summary(log):
    """The table of one run's log (read with ``data="metrics"`` at least): per case its status,
    RMS and maximum tracking error, RMS correction, RMS Δu rate, limited percentage, bias and
    evaluation cost J (:mod:`msev_cli.metrics`), their units on the line under the header."""
    units = case_units([log])
    samples = int(log.config.get("samples") or 0)
    head = f"{'case':<11} {'status':<9}" + "".join(f"{h:>{_CELL}}" for h, _, _ in RUN_COLUMNS)
    unit_row = " " * 21 + "".join(f"{unit_label(metric_unit(units, k)):>{_CELL}}"
                                  for _, k, _ in RUN_COLUMNS)  # fmt: skip
    lines = [head, unit_row]
    for case in log.cases:
        attrs = log.group_attrs.get(f"cases/{case}", {})
        status = str(attrs.get("status", "unknown"))
        values = [_limited_pct(log, case, samples) if name == "du_limited_fraction"
                  else _value(log, case, name) for _, _, name in RUN_COLUMNS]  # fmt: skip
        line = f"{case:<11} {status:<9}" + "".join(f"{_num(v):>{_CELL}}" for v in values)
        if status != "complete":
            line = shorten(
                f"{line}  at step {attrs.get('failed_step', -1)}: {attrs.get('reason', '')}"
            )
        lines.append(line.rstrip())
    return "\n".join(lines)


#: The health of the adaptive loop (issue 22 §5, docs/model.md): (header, units, the log's metric,
#: its scale). ``unstable`` and ``NMP`` are the percentages of the steps run whose frozen-time
#: closed loop has radius ≥ 1 and whose B̂ has a zero outside the unit circle.
HEALTH_COLUMNS = (
    ("unstable", "%", "unstable_fraction", 100.0),
    ("NMP", "%", "nmp_fraction", 100.0),
    ("Θ error", "1", "parameter_error", 1.0),
    ("h error", "1", "model_error", 1.0),
)


def health_summary(log):
    """The lines under :func:`run_summary`: per case that has any, the health of its adaptive
    loop (:data:`HEALTH_COLUMNS`); empty when no case has one (a PID alone, an older log)."""
    rows = []
    for case in log.cases:
        values = [scale * _value(log, case, name) for _, _, name, scale in HEALTH_COLUMNS]
        if any(np.isfinite(v) for v in values):
            rows.append(f"{case:<21}" + "".join(f"{_num(v):>{_CELL}}" for v in values))
    if not rows:
        return ""
    head = f"{'health of the loop':<21}" + "".join(f"{h:>{_CELL}}" for h, *_ in HEALTH_COLUMNS)
    unit_row = " " * 21 + "".join(f"{unit_label(u):>{_CELL}}" for _, u, *_ in HEALTH_COLUMNS)
    return "\n".join([head, unit_row, *rows])


def sweep_summary(paths, root=None):
    """The summary of the logs ``paths`` of a sweep (``root``: their common directory)."""
    from ..log import read_logs

    rows, unreadable = [], []
    for entry in read_logs(paths, data="metrics", config=False):
        if isinstance(entry, MsevError):
            unreadable.append(str(entry))
            continue
        parent = entry.path.parent
        label = str(parent.relative_to(root)) if root is not None else parent.name
        cases = {c: (entry.group_attrs.get(f"cases/{c}", {}).get("status"),
                     _value(entry, c, "rms_tracking_error")) for c in entry.cases}  # fmt: skip
        rows.append(JobRow(label, entry.complete, entry.attrs.get("error", ""), cases))
    return format_sweep(rows, unreadable)


@dataclass
class JobRow:
    """What a sweep's summary shows of one job: its ``label``, whether it is ``complete``, its
    ``error`` and, per case in the order run, ``(status, RMS tracking error)``."""

    label: str
    complete: bool
    error: str
    cases: dict


def format_sweep(rows, unreadable=()):
    """The summary's text: a line per job of ``rows`` (:class:`JobRow`) up to :data:`JOB_LINES`
    jobs, else per case the mean, smallest and largest RMS tracking error; then a line per
    ``unreadable`` log."""
    if not rows:
        return "no readable log"
    cases = []
    for row in rows:
        cases += [c for c in row.cases if c not in cases]
    lines = []
    if len(rows) <= JOB_LINES:
        lines.append("RMS tracking error per job and case")
        lines += _job_table(rows, cases)
    else:
        lines.append(
            f"{len(rows)} jobs; RMS tracking error per case over the jobs that completed it:"
        )
        lines.append(f"{'case':<11} {'jobs':>5} {'failed':>7} {'mean':>10} {'smallest':>10} "
                     f"{'largest':>10}")  # fmt: skip
        for case in cases:
            ran = [row.cases[case] for row in rows if case in row.cases]
            values = np.array([rms for status, rms in ran if status == "complete"], dtype=float)
            failed = sum(status != "complete" for status, _ in ran)
            values = values[np.isfinite(values)]
            stats = (values.mean(), values.min(), values.max()) if values.size else (np.nan,) * 3
            lines.append(f"{case:<11} {len(ran):>5} {failed:>7} "
                         + " ".join(f"{_num(v):>10}" for v in stats))  # fmt: skip
    lines += [shorten(f"unreadable: {text}") for text in unreadable]
    return "\n".join(lines)


def _job_table(rows, cases):
    """A row per job and a column per case; the cases that do not fit in :data:`WIDTH` columns
    beside the job's label continue in another block; a failed job's error after its values."""
    label = max(len("job"), *(len(row.label) for row in rows))
    widths = {c: max(len(c), 7) for c in cases}
    blocks, block, used = [], [], label
    for c in cases:
        if block and used + 2 + widths[c] > WIDTH:
            blocks.append(block)
            block, used = [], label
        block.append(c)
        used += 2 + widths[c]
    blocks.append(block)
    lines = []
    for block in blocks:
        lines.append(f"{'job':<{label}}" + "".join(f"  {c:>{widths[c]}}" for c in block))
        for row in rows:
            cells = "".join(
                f"  {_num(row.cases[c][1]) if c in row.cases else '':>{widths[c]}}" for c in block
            )
            lines.append(f"{row.label:<{label}}{cells}".rstrip())
    failed = [row for row in rows if not row.complete]
    lines += [shorten(f"{row.label}: failed: {row.error}") for row in failed]
    return lines
