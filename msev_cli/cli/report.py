"""``msev report``: the command line of :func:`msev_cli.report.report`."""

from __future__ import annotations

import argparse

from .compose import ArgumentParser

__all__ = ["cmd_report", "report_parser"]


def report_parser():
    parser = ArgumentParser(
        prog="msev report",
        description=(
            "Turn msev logs into the paper's figures 3-17, tables (CSV, Markdown, LaTeX), sweep "
            "figures and an index.html. PATH is a log.h5, a run directory, or a folder searched "
            "recursively for log.h5 files (a sweep). Reads logs only; never re-simulates. A "
            "figure that no log provides is skipped with a line naming the run it needs; failed "
            "or unreadable runs are listed in the report. See docs/report.md."
        ),
        epilog=(
            "examples:\n  msev report runs/2026-12-13_10-00-00\n  msev report runs/multirun"
            "\n  msev report runs/paper --format png,pdf --out paper-figures"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("path", metavar="PATH", help="log.h5, run directory or sweep directory")
    parser.add_argument(
        "--out", metavar="DIR", help="output directory (default: PATH/report/, or the log's "
        "directory/report/ for a log file)"
    )  # fmt: skip
    parser.add_argument(
        "--format", default="png", metavar="FMT[,FMT]",
        help="figure formats, comma-separated, among png, pdf, svg (default: png)",
    )  # fmt: skip
    parser.add_argument(
        "--titles", action=argparse.BooleanOptionalAction, default=False,
        help="draw each figure's caption into it as its title (default: none; the captions are "
        "in tables/figures.csv and under each figure in index.html)",
    )  # fmt: skip
    return parser


def _formats(text):
    """``--format``'s value checked before any log is read: one line naming it, and the closest
    format, otherwise (``--format pgn: must be one or more of png, pdf, svg; did you mean png?``)."""
    from ..errors import MsevError, UsageError
    from ..report.build import FORMATS, check_formats
    from ..validators import did_you_mean

    try:
        return check_formats(text)
    except MsevError:
        wrong = [f for f in text.split(",") if f.strip().lower().lstrip(".") not in FORMATS]
        hint = did_you_mean(wrong[0].strip().lower(), FORMATS) if wrong else ""
        rule = f"must be one or more of {', '.join(FORMATS)}{'; ' + hint if hint else ''}"
        raise UsageError(f"invalid argument: --format {text}: {rule}") from None


def cmd_report(args):
    from ..report import report

    opts = report_parser().parse_args(args)
    formats = _formats(opts.format)
    return report(opts.path, out=opts.out, formats=formats, titles=opts.titles)


# --------------------------------------------------------------------------------------------
# msev rerun
