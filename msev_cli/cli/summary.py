"""What ``msev run`` prints at the end: a short table of the run, or of the sweep.

A run: one line per case with its status, the RMS and maximum tracking error, the RMS correction
and the Δu clips. A sweep: one line per job (up to :data:`JOB_LINES` jobs), else per case the mean,
smallest and largest RMS tracking error over the jobs; then the failures. The text fits in 100
columns; the full numbers are in the logs and in ``msev report``. It is printed on stdout, always
(the progress bars are what ``progress=false`` and a non-terminal silence).
"""

from __future__ import annotations

import numpy as np

from ..errors import MsevError

__all__ = ["JOB_LINES", "run_summary", "sweep_summary"]

#: A sweep of more jobs than this is summarised per case instead of per job.
JOB_LINES = 20


def _value(log, case, name):
    value = log.data.get(f"metrics/{case}/{name}")
    return float(np.asarray(value).reshape(-1)[0]) if value is not None else float("nan")


def _unit(log):
    """The output's and the correction's units: JSBSim's elevator command is normalised."""
    return {"aircraft": ("m", "rad"), "jsbsim": ("m", "")}.get(log.plant_kind, ("", ""))


def _num(value, digits=4):
    return "-" if not np.isfinite(value) else f"{value:.{digits}g}"


def run_summary(log):
    """The table of one run's log (read with ``data="metrics"`` at least)."""
    out_unit, in_unit = _unit(log)
    samples = int(log.config.get("samples") or 0)
    head = (f"{'case':<11} {'status':<9} {'RMS error':>11} {'max error':>11} "
            f"{'RMS Δu':>11} {'Δu clips':>16}")  # fmt: skip
    lines = [head]
    for case in log.cases:
        attrs = log.group_attrs.get(f"cases/{case}", {})
        status = str(attrs.get("status", "unknown"))
        clips = int(attrs.get("events_du_clips", 0))
        share = f" ({100 * clips / samples:.0f} %)" if samples else ""
        line = (f"{case:<11} {status:<9} "
                f"{_num(_value(log, case, 'rms_tracking_error')) + ' ' + out_unit:>11} "
                f"{_num(_value(log, case, 'max_tracking_error')) + ' ' + out_unit:>11} "
                f"{_num(_value(log, case, 'rms_correction')) + ' ' + in_unit:>11} "
                f"{str(clips) + share:>16}")  # fmt: skip
        if status != "complete":
            line += f"  at step {attrs.get('failed_step', -1)}: {attrs.get('reason', '')}"[:100]
        lines.append(line.rstrip())
    return "\n".join(lines)


def sweep_summary(paths, root=None):
    """The summary of the logs ``paths`` of a sweep (``root``: their common directory)."""
    from ..log import read_logs

    logs, unreadable = [], []
    for entry in read_logs(paths, data="metrics", config=False):
        if isinstance(entry, MsevError):
            unreadable.append(str(entry))
        else:
            logs.append(entry)
    if not logs:
        return "no readable log"

    def label(log):
        parent = log.path.parent
        return str(parent.relative_to(root)) if root is not None else parent.name

    cases = []
    for log in logs:
        cases += [c for c in log.cases if c not in cases]
    lines = []
    if len(logs) <= JOB_LINES:
        width = max(len(label(log)) for log in logs)
        lines.append(f"{'job':<{width}}  RMS tracking error per case")
        for log in logs:
            values = "  ".join(f"{c} {_num(_value(log, c, 'rms_tracking_error'))}"
                               for c in log.cases)  # fmt: skip
            lines.append(f"{label(log):<{width}}  {values}"[:100] if log.complete else
                         f"{label(log):<{width}}  failed: {log.attrs.get('error', '')}"[:100])  # fmt: skip
    else:
        lines.append(
            f"{len(logs)} jobs; RMS tracking error per case over the jobs that completed it:"
        )
        lines.append(f"{'case':<11} {'jobs':>5} {'failed':>7} {'mean':>10} {'smallest':>10} "
                     f"{'largest':>10}")  # fmt: skip
        for case in cases:
            rows = [log for log in logs if case in log.cases]
            ok = [log for log in rows
                  if log.group_attrs.get(f"cases/{case}", {}).get("status") == "complete"]  # fmt: skip
            values = np.array([_value(log, case, "rms_tracking_error") for log in ok])
            values = values[np.isfinite(values)]
            stats = (values.mean(), values.min(), values.max()) if values.size else (np.nan,) * 3
            lines.append(f"{case:<11} {len(rows):>5} {len(rows) - len(ok):>7} "
                         + " ".join(f"{_num(v):>10}" for v in stats))  # fmt: skip
    lines += [f"unreadable: {text}"[:100] for text in unreadable]
    return "\n".join(lines)
