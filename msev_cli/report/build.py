"""Writing a report: the logs found under a path and read as runs (:func:`load_runs`), and every
file of the report written from them, with the summary printed (:func:`report`). The face
:mod:`msev_cli.report` re-exports the public names.
"""

from __future__ import annotations

import re
import sys
import textwrap
from pathlib import Path

from ..errors import LogError, MsevError
from ..log import RunLog, find_logs, read_log
from ..metrics import BURN_IN
from .log_values import case_units, mixed_plants, shorten

# pandas, matplotlib and scipy are imported when a report is written, not on import, so that a bad
# PATH is reported at once.

__all__ = ["FORMATS", "default_out", "load_runs", "report"]

FORMATS = ("png", "pdf", "svg")
"""Figure formats ``report`` can write."""

TABLES_DIR = "tables"
INDEX_NAME = "index.html"

RUN_LINES = 40
"""The summary prints one table per run when those take at most this many lines; else one table
of the cases over all runs (:func:`~msev_cli.report.tables.compact_over_runs`), so that a study
of 20 seeds × 9 cases prints some 25 lines, not 800."""

LISTED_PROBLEMS = 8
"""Failed or unreadable runs listed one line each in the summary of many runs; the others are
counted (every one is on the index page and in ``tables/jobs.csv``)."""


_SAVE_METADATA = {"png": {}, "pdf": {"CreationDate": None}, "svg": {"Date": None}}


def check_formats(formats) -> tuple[str, ...]:
    """``"png,pdf"`` or ``["png", "pdf"]`` → ``("png", "pdf")``; MsevError for an unknown one."""
    if isinstance(formats, str):
        formats = formats.split(",")
    out = []
    for item in formats:
        fmt = str(item).strip().lower().lstrip(".")
        if fmt not in FORMATS:
            raise MsevError(f"--format {item!r}: must be one or more of {', '.join(FORMATS)}")
        if fmt not in out:
            out.append(fmt)
    if not out:
        raise MsevError(f"--format: give at least one of {', '.join(FORMATS)}")
    return tuple(out)


def default_out(path) -> Path:
    """``PATH/report`` for a directory; ``<the log's directory>/report`` for a log file."""
    path = Path(path)
    return (path.parent if path.is_file() else path) / "report"


def _label(log_path, root) -> str:
    base = root if root.is_dir() else log_path.parent
    rel = log_path.parent.relative_to(base) if log_path.is_relative_to(base) else log_path.parent
    text = rel.as_posix()
    return log_path.parent.resolve().name if text in ("", ".") else text


def load_runs(path) -> list:
    """Every log under ``path`` (see :func:`msev_cli.log.find_logs`), read, as a list of
    :class:`~msev_cli.log.RunLog`, each labelled with its directory relative to ``path``
    (:attr:`~msev_cli.log.RunLog.label`).

    A log that cannot be read is kept as a :class:`~msev_cli.log.RunLog` that holds only its path,
    its label and why (:attr:`~msev_cli.log.RunLog.read_error`; its status is ``unreadable``),
    unless it is the only one: then, as for a missing path, :class:`~msev_cli.errors.LogError` is
    raised. It is also raised when ``path`` holds no log at all or none that can be read.
    """
    root = Path(path)
    paths = find_logs(root)
    if not paths:
        raise LogError(f"{root}: no log.h5 found")
    runs = []
    for p in paths:
        try:
            log = read_log(p)
        except LogError as exc:
            if len(paths) == 1:
                raise
            log = RunLog(p, read_error=str(exc))
        log.label = _label(p, root)
        runs.append(log)
    if not any(log.readable for log in runs):
        raise LogError(f"{root}: none of its {len(runs)} log.h5 files is a readable msev log")
    return runs


def _clean(out_dir):
    """Remove the files an earlier report wrote into ``out_dir`` (and nothing else)."""
    patterns = [f"{p}.{ext}" for p in ("fig[0-9][0-9]_*", "sweep_*", "comparison_*")
                for ext in FORMATS]  # fmt: skip
    patterns.append(INDEX_NAME)
    victims = [f for pattern in patterns for f in out_dir.glob(pattern)]
    tables = out_dir / TABLES_DIR
    if tables.is_dir():
        victims += [f for ext in ("csv", "md", "tex") for f in tables.glob(f"*.{ext}")]
    for f in victims:
        if f.is_file():
            f.unlink()


def _save(fig, out_dir, name, formats) -> dict:
    """Save ``fig`` as ``out_dir/name.<fmt>`` for each format; return format -> file name."""
    from .figure_style import DPI

    files = {}
    for i, fmt in enumerate(formats):
        path = out_dir / f"{name}.{fmt}"
        kwargs = {"dpi": DPI} if fmt == "png" else {}
        fig.savefig(path, format=fmt, metadata=_SAVE_METADATA[fmt], **kwargs)
        files[fmt] = path.name
        if i == 0:
            fig.set_layout_engine("none")  # keep the layout of the first save for the others
    fig.clear()
    return files


class _Tables:
    def __init__(self, out_dir):
        self.out_dir, self.entries = out_dir, []

    def add(self, name, title, frame, index=True, display=None, notes=()):
        from .page import TableEntry
        from .tables import write_table

        paths = write_table(
            frame, self.out_dir / TABLES_DIR / name, index=index, caption=title, display=display
        )
        files = [p.relative_to(self.out_dir).as_posix() for p in paths]
        shown = frame if display is None else display
        self.entries.append(TableEntry(name, title, files, shown, index, list(notes)))


def report(path, out=None, formats=("png",), stream=None, titles=False) -> int:
    """Write the report of the logs under ``path``; return the exit code (0).

    Parameters
    ----------
    path : path-like
        A ``log.h5``, a run directory, or a directory searched recursively (a sweep).
    out : path-like, optional
        Output directory; default :func:`default_out` (``PATH/report``).
    formats : sequence of str or str
        Figure formats among ``png``, ``pdf``, ``svg`` (``"png,pdf"`` is accepted).
    stream : file, optional
        Where the summary is printed (default ``sys.stdout``).
    titles : bool
        Draw each figure's caption into it as its title. Off by default: a paper sets the
        captions itself (below the figure, from ``tables/figures.csv``), and ``index.html`` shows
        them under each figure.

    Returns
    -------
    int
        0 when the report was written, also when some runs failed or some logs in a folder could
        not be read (they are listed in the report and in the summary).

    Raises
    ------
    msev_cli.errors.LogError
        ``path`` is missing, holds no readable log, or is a single log that cannot be read.
    msev_cli.errors.MsevError
        An unknown format, or an output directory that cannot be written.

    Notes
    -----
    Writes ``figNN_<slug>.<fmt>`` for each paper figure some log provides (a line saying which run
    would provide each other one), ``sweep_*.<fmt>`` for a sweep (a line for a heat map not drawn
    because every panel is constant), ``tables/*.csv|md|tex`` and ``index.html`` into the output
    directory; files of an earlier report there are replaced. The summary printed is one compact
    table per run (:func:`~msev_cli.report.tables.compact_table`) when they take at most
    :data:`RUN_LINES` lines, else one table of the cases over all runs
    (:func:`~msev_cli.report.tables.compact_over_runs`), its lines at most 100 characters wide;
    the full tables are the files. Its first line is a warning when the logs mix plants
    (:func:`~msev_cli.report.log_values.mixed_plants`).
    """
    stream = stream or sys.stdout
    formats = check_formats(formats)
    root = Path(path)
    runs = load_runs(root)

    import pandas as pd

    from .comparison import comparable, comparison_table, csv_frame
    from .comparison import headers as comparison_headers
    from .comparison_figures import (
        distribution_figure,
        open_loop_cases,
        open_loop_figure,
        pareto_figure,
        traces_figure,
    )
    from .figures import FIGSIZE, FIGURES, ROW_GROUPS, add_title, caption, select
    from .page import FigureEntry, write_index
    from .paired import METRICS as PAIRED_METRICS
    from .paired import NOTE as PAIRED_NOTE
    from .paired import REFERENCE, paired_figure, paired_table
    from .sweep_aggregation import pivots, summary_table
    from .sweep_factors import jobs_table
    from .sweep_figures import sweep_figures
    from .tables import case_table, cases_table, compact_legend

    out_dir = Path(out) if out is not None else default_out(root)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / TABLES_DIR).mkdir(exist_ok=True)
    except OSError as exc:
        raise MsevError(f"{out_dir}: cannot write the report here ({exc.strerror})") from None
    _clean(out_dir)
    logs = [r for r in runs if r.readable]
    per_run = {r.label: case_table(r) for r in logs if r.cases}

    tables = _Tables(out_dir)
    cases = cases_table(runs, per_run)
    tables.add(
        "cases",
        "Per run and case: tracking error, correction, saturation, final estimates",
        cases,
        notes=["saturation_pct: percent of samples with the input at a bound. du_clips, "
               "du_clip_pct: number and percent of the steps whose correction Δu was clipped at "
               "the case's bound (controller.du_max, or its controller.case_overrides entry). "
               "time_constant_agreement: median of |ln(τ_ARMAX/τ_lin)| after the first "
               f"{BURN_IN * 100:g} % of the run (0: identical; 0.69: a factor of two)."],
    )  # fmt: skip

    jobs = None
    if len(runs) > 1:
        jobs = jobs_table(runs)
        tables.add("jobs", "Sweep: one row per job, its overrides as columns", jobs)
        pivot_tables = pivots(jobs)
        for p in pivot_tables:
            stem = f"pivot_{p.metric}_{p.case}{p.suffix}"
            group = ", ".join(f"{k} = {v}" for k, v in p.group.items())
            title = f"{p.metric} of the {p.case} case over N × n" + (f" ({group})" if group else "")
            note = "mean ± 95 % CI over seeds" if p.replicated else "one run per cell"
            tables.add(stem, title, p.table("mean"), display=p.display(), notes=[note])
            if p.replicated:
                tables.add(f"{stem}_ci95", title + ": 95 % CI half-width", p.table("ci"))
        summary = summary_table(jobs)
        if summary is not None:
            numeric, display = summary
            tables.add(
                "summary", "Mean ± 95 % CI over repeated seeds", numeric, display=display,
                notes=["Student-t interval of the mean; failed cases are left out."],
            )  # fmt: skip

    compare = comparable(runs, jobs)
    paired = None
    if compare:
        units = case_units(logs)
        numeric, display = comparison_table(runs)
        tables.add(
            "comparison", "Controllers compared: mean ± 95 % CI over the seeds, the least J first",
            csv_frame(numeric, units),
            display=display.rename(columns=comparison_headers(units)),
            notes=["Failed cases are counted, not averaged. saturation_pct: percent of samples "
                   "with the input at a bound. du_clips, du_clip_pct: number and percent of the "
                   "steps whose correction was limited (clipped at the case's du_max). "
                   "rms_correction_rate: RMS of Δu(k) − Δu(k−1). tracking_bias: mean tracking "
                   "error after the transient (evaluation.transient). evaluation_cost: J = E{e²} "
                   "+ ρ_u·E{Δu²} + ρ_r·E{(Δu(k) − Δu(k−1))²}. unstable_pct, nmp_pct: percent "
                   "of the steps whose frozen-time closed loop ρ(Φ̂ + Ψ̂M) ≥ 1, whose B̂ has a "
                   "zero outside the unit circle; parameter_error: mean ‖Θ̂ − Θ‖/‖Θ‖ after the "
                   "transient, where the plant is known (ARMAX); model_error: mean ‖ĥ − h‖/‖h‖ "
                   "of the first 20 Markov parameters of B̂/Â and of the truth (ARMAX, or the "
                   "true aircraft linearised at the nominal point) after the transient. step_us: the controller's wall "
                   "time per step (estimator included), in microseconds."],
        )  # fmt: skip
        paired = paired_table(runs, units=units)
        if paired is not None:
            tables.add(
                "comparison_paired",
                f"Every law against {REFERENCE}, paired by seed (Δ = law − {REFERENCE}), the "
                "least mean ΔJ first",
                csv_frame(paired[0], units, {**PAIRED_METRICS, "tost_margin": ("", "output")}),
                display=paired[1], notes=[PAIRED_NOTE],
            )  # fmt: skip

    def finish(fig):
        """The caption of ``fig``, drawn into it as its title when ``titles`` is set."""
        if titles:
            add_title(fig)
        return caption(fig).replace("\n", " ")

    def wide(fig):
        return bool(fig.get_size_inches()[0] > FIGSIZE[0] + 0.1)

    figures, skipped = [], []
    if compare:
        for name, draw in (
            ("comparison_pareto", pareto_figure),
            ("comparison_rms_distribution", distribution_figure),
            ("comparison_traces", traces_figure),
            ("comparison_open_loop", open_loop_figure),
        ):
            fig = draw(runs, units)
            if fig is None:
                continue
            title, is_wide = finish(fig), wide(fig)
            files = _save(fig, out_dir, name, formats)
            figures.append(FigureEntry(name, title, files, "all runs", None, "comparison",
                                       group="comparison", wide=is_wide))  # fmt: skip
        if paired is not None and len(paired[0]):
            fig = paired_figure(paired[0], units, not_drawn=open_loop_cases(runs))
            title, is_wide = finish(fig), wide(fig)
            files = _save(fig, out_dir, "comparison_paired", formats)
            figures.append(FigureEntry("comparison_paired", title, files, "all runs", None,
                                       "comparison", group="comparison_paired", wide=is_wide))  # fmt: skip
    for spec in FIGURES:
        tag = f"fig{spec.number:02d}"
        log = select(spec, logs)
        if log is None:
            skipped.append(spec.missing(logs))
            continue
        try:
            fig = spec.draw(log)
        except Exception as exc:  # noqa: BLE001 - one bad log must not stop the report
            skipped.append(f"{tag} could not be drawn from {log.label}: {exc}")
            continue
        # the caption as drawn (fig14's names the model order, fig12's the clips); _save clears
        title = finish(fig) or spec.caption
        files = _save(fig, out_dir, spec.name, formats)
        group = ROW_GROUPS.get(spec.number, "")
        figures.append(FigureEntry(spec.name, title, files, log.label, spec.case, group=group))

    sweep_notes = []
    if jobs is not None:
        for name, _, fig in sweep_figures(jobs, case_units(logs), pivot_tables, sweep_notes):
            title, is_wide = finish(fig), wide(fig)
            files = _save(fig, out_dir, name, formats)
            group = re.sub(r"_(vs_horizon|vs_order|heatmap)", "", name, count=1)
            figures.append(FigureEntry(name, title, files, "all jobs", None, "sweep",
                                       group=group, wide=is_wide))  # fmt: skip

    manifest = pd.DataFrame(
        [{"figure": f.name, "title": f.title, "run": f.source, "case": f.case or "",
          "files": " ".join(f.files.values())} for f in figures],
        columns=["figure", "title", "run", "case", "files"],
    )  # fmt: skip
    tables.add("figures", "Figures written and the run each comes from", manifest, index=False)
    index = write_index(out_dir, root, runs, figures, skipped + sweep_notes, tables.entries)

    mixed = mixed_plants(logs)
    if mixed:
        print(f"warning: {mixed}", file=stream)
    if _run_lines(runs, per_run) <= RUN_LINES:
        _print_runs(runs, per_run, stream)
    else:
        _print_over_runs(root, runs, cases, stream)
    if per_run:
        print(compact_legend(case_units(logs)), file=stream)
        print(f"full tables: {out_dir / TABLES_DIR}/cases.csv (.md, .tex)", file=stream)
    for line in skipped + sweep_notes:
        print(shorten(line), file=stream)
    print(f"report: {index} ({len(figures)} figures, {len(tables.entries)} tables)", file=stream)
    return 0


def _run_lines(runs, per_run) -> int:
    """About how many lines :func:`_print_runs` prints: per run its heading, its error and its
    table (a heading, its units, a row per case)."""
    return sum(1 + bool(run.error) + (len(per_run[run.label]) + 2 if run.label in per_run else 0)
               for run in runs)  # fmt: skip


def _print_runs(runs, per_run, stream):
    """The summary of a few runs: each one's path and status, its error, its compact table."""
    from .tables import compact_table

    for run in runs:
        if not run.readable:
            print(f"! {run.error}", file=stream)
            continue
        print(f"== {run.path}  [status: {run.status}]", file=stream)
        if run.error:
            for line in textwrap.wrap(f"error: {run.error}", 97):
                print(f"   {line}", file=stream)
        if run.label in per_run:
            print(compact_table(per_run[run.label], case_units([run]), legend=False), file=stream)


def _print_over_runs(root, runs, cases, stream):
    """The summary of many runs: how many of each status, the failed and unreadable ones (up to
    :data:`LISTED_PROBLEMS`, one line each), and one table of the cases over all runs."""
    from .tables import compact_over_runs

    counts = {}
    for run in runs:
        counts[run.status] = counts.get(run.status, 0) + 1
    states = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    print(f"== {len(runs)} runs under {root}  [{states}]", file=stream)
    problems = [run for run in runs if run.status != "complete"]
    for run in problems[:LISTED_PROBLEMS]:
        text = run.error if not run.readable else f"{run.label}: {run.error}"
        print(shorten(f"! {text}"), file=stream)
    if len(problems) > LISTED_PROBLEMS:
        print(f"! … and {len(problems) - LISTED_PROBLEMS} more failed or unreadable runs "
              "(index.html, tables/jobs.csv)", file=stream)  # fmt: skip
    if len(cases):
        print(compact_over_runs(cases, units=case_units(runs)), file=stream)
