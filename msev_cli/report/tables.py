"""Tables of a run or a sweep, built with pandas from logs only.

Every table is written three ways by :func:`write_table`: CSV (full precision, for pandas and
spreadsheets), Markdown and LaTeX (four significant digits, for reading and for papers). The Markdown
and LaTeX writers are small and local, so msev needs neither ``tabulate`` nor ``jinja2``.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from ..innovations import split_theta
from .log_values import (
    COUNTS,
    METRICS,
    case_metric_values,
    metric_unit,
    model_order,
    unit_label,
)

__all__ = [
    "case_table",
    "cases_table",
    "compact_legend",
    "compact_over_runs",
    "compact_table",
    "format_value",
    "to_latex",
    "to_markdown",
    "write_table",
]


def _last_finite(rows):
    """The last row of ``rows`` whose values are all finite; NaN everywhere when there is none."""
    rows = np.asarray(rows, dtype=float)
    ok = np.all(np.isfinite(rows), axis=1)
    return rows[ok][-1] if ok.any() else np.full(rows.shape[1], np.nan)


def case_table(log):
    """One row per case of the log (:attr:`~msev_cli.log.RunLog.cases`): status, metrics and final
    parameter estimates [a, b, d].

    Parameters
    ----------
    log : msev_cli.log.RunLog

    Returns
    -------
    pandas.DataFrame
        Indexed by case name. Columns: ``status``; ``failed_step`` and ``reason`` when a case
        failed; ``rms_tracking_error``, ``max_tracking_error``, ``rms_correction``,
        ``rms_correction_rate`` (RMS of Δu(k) − Δu(k−1)), ``saturation_pct`` (percent of samples
        with the input at a bound), ``du_clips`` and ``du_clip_pct`` (the number and percent of
        steps whose Δu was limited: clipped at the case's bound), ``tracking_bias`` (the mean
        tracking error after the transient), ``evaluation_cost`` (J, :mod:`msev_cli.metrics`),
        ``time_constant_agreement`` (when the log has the time constants or the stored metric),
        the loop's health: ``unstable_pct`` and ``nmp_pct`` (the percent of steps whose
        frozen-time closed loop has radius ≥ 1, whose B̂ is non-minimum-phase) and
        ``parameter_error`` (where the plant's ARMAX parameters are known) and ``model_error``
        (where a linear truth is: the ARMAX plant's, the aircraft's linearisation);
        ``recovery_time`` and ``peak_error_after_event`` (a run with a scenario's events);
        then the last finite Θ̂ as ``a1..an, b1..bn, d1..dn``, n the config's ``model.order``
        (:func:`~msev_cli.report.log_values.model_order`). A case that logged no ``theta`` (a
        model-free law), or one whose Θ̂ is not 3n wide, has no parameter values: its cells are
        empty. Metric columns that are NaN for every case are left out.
    """
    rows = []
    any_failed = False
    for name in log.cases:
        case = log.case(name)
        attrs = log.group_attrs.get(f"cases/{name}", {})
        row = {"case": name, "status": str(attrs.get("status", "unknown"))}
        if row["status"] != "complete":
            any_failed = True
        row["failed_step"] = int(attrs.get("failed_step", -1))
        row["reason"] = str(attrs.get("reason", ""))
        row.update(case_metric_values(log, name))
        theta = case.get("theta")
        n = None if theta is None else model_order(log, theta)
        if n is not None:
            last = _last_finite(theta)
            for label, values in zip("abd", split_theta(last, n), strict=True):
                row.update({f"{label}{i + 1}": float(v) for i, v in enumerate(values)})
        rows.append(row)
    if not rows:
        return pd.DataFrame(columns=["status"]).rename_axis("case")
    table = pd.DataFrame(rows).set_index("case")
    if not any_failed:
        table = table.drop(columns=["failed_step", "reason"])
    empty = [c for c in METRICS if c in table and table[c].isna().all()]
    return _counts_as_integers(table.drop(columns=empty))


def _counts_as_integers(table, suffix=""):
    """``table`` with its count columns (:data:`~msev_cli.report.log_values.COUNTS`, named
    ``<count><suffix>`` or ``<case>.<count>``) as nullable integers: ``1173``, not ``1173.0``."""
    for col in table.columns:
        name = str(col).rsplit(".", 1)[-1]
        if name in {f"{c}{suffix}" for c in COUNTS}:
            table[col] = table[col].astype(float).round().astype("Int64")
    return table


def cases_table(runs, per_run=None):
    """Every case of every readable run, one row each: the run's label and :func:`case_table`.

    Parameters
    ----------
    runs : list of msev_cli.log.RunLog
        The logs (:func:`msev_cli.report.load_runs`); those not readable are left out.
    per_run : dict, optional
        Log label -> its :func:`case_table`, when the caller has them already.

    Returns
    -------
    pandas.DataFrame
        Indexed by (``run``, ``case``); failed cases carry ``failed_step`` and ``reason``.
    """
    frames = []
    for run in runs:
        if not run.readable or not run.cases:
            continue
        table = per_run[run.label] if per_run else case_table(run)
        table = table.reset_index()
        table.insert(0, "run", run.label)
        frames.append(table)
    if not frames:
        return pd.DataFrame(columns=["run", "case", "status"]).set_index(["run", "case"])
    table = pd.concat(frames, ignore_index=True)
    params = sorted(
        (c for c in table.columns if c[:1] in "abd" and c[1:].isdigit()),
        key=lambda c: ("abd".index(c[0]), int(c[1:])),
    )
    others = [c for c in table.columns if c not in params]
    table = table[others + params]
    if "failed_step" in table:
        table["failed_step"] = table["failed_step"].fillna(-1).astype(int)
        table["reason"] = table["reason"].fillna("")
    return _counts_as_integers(table.set_index(["run", "case"]))


#: The columns of :func:`compact_table`: a column of :func:`case_table` -> (its short header, its
#: units key of :data:`~msev_cli.report.log_values.METRICS`, None for no units row cell).
COMPACT = {
    "status": ("status", None),
    "rms_tracking_error": ("rms e", "output"),
    "max_tracking_error": ("max |e|", "output"),
    "rms_correction": ("rms Δu", "input"),
    "rms_correction_rate": ("Δu rate", "input"),
    "saturation_pct": ("sat", "%"),
    "du_clip_pct": ("limited", "%"),
    "tracking_bias": ("bias", "output"),
    "evaluation_cost": ("J", "output²"),
    "time_constant_agreement": ("τ agr.", "1"),
    "unstable_pct": ("unst.", "%"),
    "nmp_pct": ("NMP", "%"),
    "parameter_error": ("Θ err", "1"),
    "model_error": ("h err", "1"),
    "recovery_time": ("recov.", "s"),
    "peak_error_after_event": ("peak", "output"),
}
"""The count of clipped steps, ``du_clips``, is in the files only: ``limited`` is its share of the
steps run, and both would not fit 100 columns beside the evaluation cost's metrics."""

#: The columns of the loop's health (issue 22 §5): :func:`compact_table` leaves out those that
#: would not fit.
HEALTH_COLUMNS = ("unstable_pct", "nmp_pct", "parameter_error", "model_error")

COMPACT_WIDTH = 100
"""Widest line of :func:`compact_table`, in characters."""


def _units_row(cols, spec, units):
    """The cells of the units row under a compact table's header: ``[m]``, ``[%]``, ``[-]``;
    empty for a column without units (the status, a count)."""
    units = {"output": "m", "input": "rad", **(units or {})}
    keys = [spec[c][1] for c in cols]
    return ["" if key is None else unit_label(metric_unit(units, key)) for key in keys]


def compact_table(table, units=None, width=COMPACT_WIDTH, legend=True) -> str:
    """The terminal summary of a :func:`case_table`: status and metrics with short headers, their
    units on the line below, 4 significant digits, no parameter estimates, and a line naming the
    short headers; a failed case's step and reason on lines below. No line is wider than
    ``width`` (the loop's health, :data:`HEALTH_COLUMNS`, is left out from its last column and
    case names are cut with ``…`` when they would not fit).

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`case_table`.
    units : dict, optional
        ``{"output": "m", "input": "rad"}`` (the default).
    width : int
    legend : bool
        Whether to add the line that names the short headers (:func:`compact_legend`).

    Returns
    -------
    str
    """
    cols = [c for c in COMPACT if c in table.columns]
    header = [COMPACT[c][0] for c in cols]
    unit_cells = _units_row(cols, COMPACT, units)
    body = [[format_value(v) for v in table[c]] for c in cols]
    widths = [max(len(h), len(u), *(len(v) for v in column))
              for h, u, column in zip(header, unit_cells, body, strict=True)]  # fmt: skip
    # the loop's health beside a case name of 8 characters where it fits, the last left out
    # first (it is in the files)
    while cols and cols[-1] in HEALTH_COLUMNS and 8 + sum(w + 2 for w in widths) > width:
        cols, header, unit_cells, body, widths = (v[:-1] for v in (cols, header, unit_cells,
                                                                    body, widths))  # fmt: skip
    names = [str(i) for i in table.index]
    room = max(8, width - sum(w + 2 for w in widths))
    names = [n if len(n) <= room else n[: room - 1] + "…" for n in names]
    first = max(len("case"), *(len(n) for n in names)) if names else len("case")

    def justify(col, text, w):
        return text.ljust(w) if col == "status" else text.rjust(w)

    def line(first_cell, cells):
        shown = [justify(c, t, w) for c, t, w in zip(cols, cells, widths, strict=True)]
        return "  ".join([first_cell.ljust(first), *shown]).rstrip()

    out = [line("case", header), line("", unit_cells)]
    for i, name in enumerate(names):
        out.append(line(name, [column[i] for column in body]))
    if legend:
        out += compact_legend(units, width).splitlines()
    if "status" in table:
        for name, row in table.iterrows():
            if row["status"] != "complete" and "failed_step" in table:
                text = f"{name}: failed at step {row['failed_step']}: {row.get('reason', '')}"
                out += textwrap.wrap(text, width, initial_indent="   ", subsequent_indent="     ")
    return "\n".join(out)


def compact_legend(units=None, width=COMPACT_WIDTH) -> str:
    """The lines under :func:`compact_table` that name the short headers.

    Parameters
    ----------
    units : dict, optional
        ``{"output": "m", "input": "rad"}``.
    width : int
        The widest line.

    Returns
    -------
    str
    """
    units = {"output": "m", "input": "rad", **(units or {})}
    text = (f"e: tracking error {unit_label(units['output'])}, Δu: correction "
            f"{unit_label(units['input'])}, Δu rate: RMS of Δu(k) − Δu(k−1), sat: input at a "
            "bound, limited: steps with Δu clipped at du_max, bias: mean e "
            "after the transient, J: E{e²} + ρ_u·E{Δu²} + ρ_r·E{Δu rate²}, "
            "τ agr.: median |ln(τ_ARMAX/τ_lin)|, unst.: steps with the frozen-time closed loop "
            "unstable, NMP: steps with B̂ non-minimum-phase, Θ err: ‖Θ̂ − Θ‖/‖Θ‖, h err: ‖ĥ − h‖/‖h‖ "
            "of the first 20 Markov parameters of B̂/Â and the truth's, recov.: time "
            "after the last event until e stays in its band (inf: never), peak: max |e| after "
            "the first event")  # fmt: skip
    return "\n".join(textwrap.wrap(text, width, initial_indent="   ", subsequent_indent="   "))


#: The columns of :func:`compact_over_runs`: a column of :func:`cases_table` -> (its short
#: header, its units key), as :data:`COMPACT`.
OVER_RUNS = {key: COMPACT[key] for key in (
    "rms_tracking_error", "rms_correction", "rms_correction_rate", "du_clip_pct", "tracking_bias",
    "evaluation_cost", "max_tracking_error", "saturation_pct", "time_constant_agreement",
    "unstable_pct", "nmp_pct", "parameter_error", "model_error", "recovery_time",
    "peak_error_after_event",
)}  # fmt: skip


def compact_over_runs(cases, width=COMPACT_WIDTH, units=None) -> str:
    """The terminal summary of many runs: one row per case over every run that has it, in the
    order the runs ran them. Columns: the runs, how many failed, the RMS tracking error's mean,
    smallest and largest, and the mean of the other metrics of :data:`OVER_RUNS`, over the runs in
    which the case completed (4 significant digits), their units on the line below the header.
    A line under it says so. No line is wider than ``width``: the metrics that would not fit are
    left out, the last of :data:`OVER_RUNS` first (they are in the files).

    Parameters
    ----------
    cases : pandas.DataFrame
        :func:`cases_table` of the runs, indexed by (``run``, ``case``).
    width : int
    units : dict, optional
        ``{"output": "m", "input": "rad"}`` (the default).

    Returns
    -------
    str
    """
    frame = cases.reset_index()
    order = list(dict.fromkeys(frame["case"]))
    spec = {**OVER_RUNS, "min": ("min", "output"), "max": ("max", "output")}
    metrics = [m for m in OVER_RUNS if m in frame and m != "rms_tracking_error"]
    columns = ["runs", "failed", "rms_tracking_error", "min", "max", *metrics]
    rows = {}
    for case in order:
        part = frame[frame["case"] == case]
        done = part[part["status"] == "complete"]
        rms = done["rms_tracking_error"].astype(float) if "rms_tracking_error" in done else None
        cells = {"runs": str(len(part)), "failed": str(int((part["status"] != "complete").sum()))}
        for stat, col in (("mean", "rms_tracking_error"), ("min", "min"), ("max", "max")):
            value = getattr(rms, stat)() if rms is not None and rms.notna().any() else np.nan
            cells[col] = format_value(float(value))
        for metric in metrics:
            col = done[metric].astype(float)
            cells[metric] = format_value(float(col.mean()) if col.notna().any() else np.nan)
        rows[case] = cells
    units_cells = dict(zip(columns[2:], _units_row(columns[2:], spec, units), strict=True))
    units_cells.update(runs="", failed="")
    headers = {"runs": "runs", "failed": "failed", **{c: spec[c][0] for c in columns[2:]}}
    widths = {c: max(len(headers[c]), len(units_cells[c]), *(len(r[c]) for r in rows.values()))
              for c in columns}  # fmt: skip
    first = max(len("case"), *(len(c) for c in order)) if order else len("case")
    # the metrics that fit beside a case name of 8 characters or more, the last ones left out first
    while metrics and min(first, 8) + sum(widths[c] + 2 for c in columns) > width:
        columns.remove(metrics.pop())
    first = min(first, max(8, width - sum(widths[c] + 2 for c in columns)))

    def line(name, cells):
        name = name if len(name) <= first else name[: first - 1] + "…"
        rest = [cells[c].rjust(widths[c]) for c in columns]
        return "  ".join([name.ljust(first), *rest]).rstrip()

    out = [line("case", headers), line("", units_cells), *(line(c, rows[c]) for c in order)]
    note = ("per case over the runs: rms e's mean, min and max, and the other metrics' mean, over "
            "the runs in which the case completed")  # fmt: skip
    out += textwrap.wrap(note, width, initial_indent="   ", subsequent_indent="   ")
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# writers


def format_value(value, digits=4) -> str:
    """A table cell as text: floats to ``digits`` significant digits, NaN as empty."""
    if value is None or value is pd.NA:
        return ""
    if isinstance(value, (float, np.floating)):
        if math.isnan(value):
            return ""
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.{digits}g}"
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    return str(value)


def _cells(df, index):
    frame = df.reset_index() if index else df
    header = [str(c) for c in frame.columns]
    body = [[format_value(v) for v in row] for row in frame.itertuples(index=False, name=None)]
    numeric = [pd.api.types.is_numeric_dtype(frame[c]) for c in frame.columns]
    return header, body, numeric


def to_markdown(df, index=True) -> str:
    """A GitHub-flavoured Markdown table of ``df`` (numbers right-aligned)."""
    header, body, numeric = _cells(df, index)

    def esc(text):
        return text.replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(h) for h in header) + " |"]
    lines.append("|" + "|".join("---:" if num else "---" for num in numeric) + "|")
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in body]
    return "\n".join(lines) + "\n"


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "±": r"$\pm$",
    "|": r"$|$",
}


def latex_escape(text) -> str:
    """``text`` with LaTeX's special characters escaped (and ± as ``$\\pm$``)."""
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(text))


def to_latex(df, index=True, caption=None) -> str:
    """A ``tabular`` of ``df`` with booktabs rules (``\\usepackage{booktabs}``)."""
    header, body, numeric = _cells(df, index)
    spec = "".join("r" if num else "l" for num in numeric)
    lines = []
    if caption:
        lines.append(f"% {latex_escape(caption)}")
    lines += [f"\\begin{{tabular}}{{{spec}}}", r"\toprule"]
    lines.append(" & ".join(latex_escape(h) for h in header) + r" \\")
    lines.append(r"\midrule")
    lines += [" & ".join(latex_escape(c) for c in row) + r" \\" for row in body]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def write_table(df, stem, index=True, caption=None, display=None) -> list[Path]:
    """Write ``df`` as ``stem.csv`` and ``display`` (default ``df``) as ``stem.md`` and
    ``stem.tex``; return the three paths.

    Parameters
    ----------
    df : pandas.DataFrame
        The numbers, written to CSV at full precision.
    stem : path-like
        ``tables/cases`` writes ``tables/cases.csv``, ``.md``, ``.tex``.
    index : bool
        Whether the index is written as the first column(s).
    caption : str, optional
        The Markdown file's first line and the LaTeX file's leading comment.
    display : pandas.DataFrame, optional
        What the Markdown and LaTeX files show (for example ``mean ± ci`` text cells).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.parent / f"{stem.name}.{ext}" for ext in ("csv", "md", "tex")]
    shown = df if display is None else display
    df.to_csv(paths[0], index=index)
    md = to_markdown(shown, index=index)
    paths[1].write_text((f"{caption}\n\n" if caption else "") + md, encoding="utf-8")
    paths[2].write_text(to_latex(shown, index=index, caption=caption), encoding="utf-8")
    return paths
