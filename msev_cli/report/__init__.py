"""``msev report``: the paper's figures 3–17, tables, sweep figures and an ``index.html``, from
HDF5 logs only (it never re-simulates). See ``docs/report.md``.

:func:`report` is callable from a notebook::

    from msev_cli.report import report
    report("runs/paper")                      # writes runs/paper/report/, returns 0

The figure functions (:mod:`msev_cli.report.figures`, :mod:`msev_cli.report.sweep_figures`) return
matplotlib Figures, and the table functions (:mod:`msev_cli.report.tables`,
:mod:`msev_cli.report.sweep_factors`, :mod:`msev_cli.report.sweep_aggregation`) return DataFrames,
for use on their own.

The modules, one concern each:

- :mod:`~msev_cli.report.build`: the logs under a path read as runs (``load_runs``), and every file
  of the report written from them, with the summary printed (``report``);
- :mod:`~msev_cli.report.log_values`: values read out of one log (config keys, the disturbance, the
  model order of a case's estimates, the metrics of a case);
- :mod:`~msev_cli.report.figures`: the paper's figures 3–17 and the choice of the log each is drawn
  from;
- :mod:`~msev_cli.report.tables`: the per-case tables and the CSV / Markdown / LaTeX writers;
- :mod:`~msev_cli.report.sweep_factors`: a sweep's factors (from the jobs' overrides) and its jobs
  table;
- :mod:`~msev_cli.report.sweep_aggregation`: means and confidence intervals over seeds, the
  summary and the N × n pivots;
- :mod:`~msev_cli.report.sweep_figures`: the metric-against-factor figures and heat maps;
- :mod:`~msev_cli.report.page`: the ``index.html``.

The cases are the ones each log lists (only the paper's figures 9–17 name the paper's ``adaptive``
and ``fixed`` cases); the plant kind is the log's ``plant_kind`` attribute, and a figure that needs
the nominal trajectory is drawn from any log that has ``/nominal``.

The names below are imported from their modules when first used, so that importing this package
loads neither pandas, matplotlib nor SciPy (a bad PATH is reported at once).
"""

from ..lazy import lazy_namespace

__all__, __getattr__, __dir__ = lazy_namespace(
    __name__,
    {
        "FORMATS": "build",
        "default_out": "build",
        "load_runs": "build",
        "report": "build",
        "case_table": "tables",
    },
)
