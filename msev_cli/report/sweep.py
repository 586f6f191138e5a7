"""Tables and figures of a sweep: one row per job, pivots over the horizon N and the model order n,
mean ± 95 % confidence intervals over repeated seeds, and metric-against-parameter figures.

The factors of a sweep are the keys of its jobs' overrides (the ``overrides`` root attribute), each
valued from the job's resolved config (typed; a config group by its ``name`` or ``kind``), plus
``horizon``, ``model.order`` and ``seed``, which are always columns. ``seed`` is the replicate: jobs
that differ only in it are averaged. Any other factor that varies (``disturbance``, say) splits the
pivots and figures into one set per value.

Aggregates use only complete cases: the metrics of a case that failed are left out (the jobs table
still shows them with the case's status).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import yaml

from ..schema import is_hydra_key
from .figures import new_figure
from .tables import METRICS, case_metric_values, config_get

__all__ = [
    "HORIZON",
    "ORDER",
    "SEED",
    "Pivot",
    "aggregate",
    "ci95",
    "factor_columns",
    "jobs_table",
    "parse_overrides",
    "pivots",
    "summary_table",
    "sweep_figures",
    "varying_factors",
]

HORIZON, ORDER, SEED = "horizon", "model.order", "seed"
_ALWAYS = (HORIZON, ORDER, SEED)
_MISSING = object()


def parse_overrides(overrides) -> dict:
    """``["+experiment=paper", "horizon=2", "hydra.x=1"]`` → ``{"experiment": "paper",
    "horizon": "2"}``: keys without their ``+``/``~`` prefix, Hydra's own keys dropped."""
    if isinstance(overrides, str):
        overrides = [overrides]
    out = {}
    for item in overrides or ():
        key, sep, value = str(item).partition("=")
        if not sep:
            continue
        if is_hydra_key(key):
            continue
        out[key.lstrip("+~")] = value
    return out


def _scalar(text):
    """An override's string as YAML would read it (``"2"`` → 2), or the string itself."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return value if isinstance(value, (int, float, str, bool)) or value is None else text


def _hashable(value):
    if isinstance(value, (list, tuple, dict)):
        return yaml.safe_dump(value, default_flow_style=True).strip()
    return value


def factor_value(config, key, override=None):
    """The value of factor ``key`` for a job: its config value (a group by ``name`` or ``kind``),
    else the override's value, else None."""
    value = config_get(config, key, _MISSING)
    if isinstance(value, dict):
        if override is not None:
            return _scalar(override)
        value = value.get("name", value.get("kind", _MISSING))
    if value is _MISSING:
        return None if override is None else _scalar(override)
    return _hashable(value)


def _label_overrides(label):
    """``"horizon=2,model.order=4"`` (a Hydra job directory name) → its overrides."""
    last = str(label).replace("\\", "/").rstrip("/").rsplit("/", 1)[-1]
    return parse_overrides(last.split(","))


def factor_columns(runs) -> list[str]:
    """The factor columns of a sweep: horizon, model.order, seed, then every other override key
    (and ``disturbance`` whenever a config has that section)."""
    keys = set()
    for run in runs:
        source = run.log.attrs.get("overrides") if run.log is not None else None
        keys.update(parse_overrides(source) if source is not None else _label_overrides(run.label))
        if run.log is not None and "disturbance" in run.log.config:
            keys.add("disturbance")
    others = sorted(k for k in keys if k not in _ALWAYS)
    return [*_ALWAYS, *others]


def jobs_table(runs):
    """One row per job of a sweep.

    Parameters
    ----------
    runs : list of msev_cli.report.tables.Run

    Returns
    -------
    pandas.DataFrame
        Indexed by ``run`` (the job's directory). Columns: ``status``, ``error``, the factor
        columns (see :func:`factor_columns`), then per case ``<case>.status`` and
        ``<case>.<metric>`` for the metrics of :data:`~msev_cli.report.tables.METRICS` (saturation
        in percent). An unreadable log is a row with status ``unreadable``, its error, and the
        factors read from its directory name.
    """
    factors = factor_columns(runs)
    rows = []
    for run in runs:
        row = {"run": run.label, "status": run.status, "error": run.error or ""}
        if run.log is None:
            given = _label_overrides(run.label)
            row.update({k: _scalar(given[k]) if k in given else None for k in factors})
            rows.append(row)
            continue
        log = run.log
        given = parse_overrides(log.attrs.get("overrides"))
        row.update({k: factor_value(log.config, k, given.get(k)) for k in factors})
        for case in log.cases:
            attrs = log.group_attrs.get(f"cases/{case}", {})
            row[f"{case}.status"] = str(attrs.get("status", "unknown"))
            for metric, value in case_metric_values(log, case).items():
                row[f"{case}.{metric}"] = value
        rows.append(row)
    whole = {k for k in factors if _all_int(row.get(k) for row in rows)}
    table = pd.DataFrame(rows).set_index("run")
    for key in whole:
        table[key] = pd.array([row.get(key) for row in rows], dtype="Int64")
    table.attrs["factors"] = list(factors)
    empty = [c for c in table.columns if "." in c and c.split(".", 1)[1] in METRICS]
    empty = [c for c in empty if table[c].isna().all()]
    table = table.drop(columns=empty)
    return table


def _all_int(values):
    """Whether every value that is not None is an int (not a bool), and there is one."""
    values = [v for v in values if v is not None]
    return bool(values) and all(
        isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in values
    )


def cases_of(jobs) -> list[str]:
    """The cases that appear in a jobs table, in the order adaptive, fixed, open_loop, others."""
    found = [c[: -len(".status")] for c in jobs.columns if c.endswith(".status")]
    known = [c for c in ("adaptive", "fixed", "open_loop") if c in found]
    return known + sorted(c for c in found if c not in known)


def metrics_of(jobs, case) -> list[str]:
    """The metrics with at least one value for ``case``."""
    return [m for m in METRICS if f"{case}.{m}" in jobs and jobs[f"{case}.{m}"].notna().any()]


def varying_factors(jobs) -> list[str]:
    """Factor columns (other than ``seed``) that take more than one value among readable jobs,
    without those that merely repeat earlier ones (``disturbance.kind`` beside ``disturbance``):
    a factor is kept only if it splits the jobs further than the factors kept before it."""
    readable = jobs[jobs["status"] != "unreadable"]
    strings = readable.astype({k: str for k in factor_columns_of(jobs)})
    out = []
    for key in factor_columns_of(jobs):
        if key == SEED or readable[key].dropna().astype(str).nunique() < 2:
            continue
        if key in (HORIZON, ORDER):
            out.append(key)
            continue
        before = [k for k in out if k not in (HORIZON, ORDER)]
        if before and _combinations(strings, [*before, key]) == _combinations(strings, before):
            continue
        out.append(key)
    return out


def _combinations(strings, keys) -> int:
    return len(strings[keys].drop_duplicates())


def factor_columns_of(jobs) -> list[str]:
    """The factor columns of a jobs table (recorded by :func:`jobs_table` in ``jobs.attrs``)."""
    factors = jobs.attrs.get("factors")
    if factors is None:
        cases = {c[: -len(".status")] for c in jobs.columns if c.endswith(".status")}
        factors = [
            c for c in jobs.columns
            if c not in ("status", "error") and c.split(".", 1)[0] not in cases
        ]  # fmt: skip
    return [c for c in factors if c in jobs.columns]


def ci95(values) -> float:
    """Half-width of the 95 % confidence interval of the mean of ``values`` (Student t,
    finite values only); NaN for fewer than two."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    m = values.size
    if m < 2:
        return float("nan")
    from scipy import stats  # only when an interval is needed: scipy.stats is slow to import

    return float(stats.t.ppf(0.975, m - 1) * values.std(ddof=1) / math.sqrt(m))


def _metric_frame(jobs):
    """Readable jobs with each case metric masked (NaN) where that case did not complete."""
    frame = jobs[jobs["status"] != "unreadable"].copy()
    for case in cases_of(jobs):
        ok = frame[f"{case}.status"] == "complete"
        for metric in METRICS:
            col = f"{case}.{metric}"
            if col in frame:
                frame[col] = frame[col].where(ok)
    return frame


def aggregate(jobs, keys):
    """Mean, 95 % CI half-width and count of every case metric over the jobs that share ``keys``.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``keys``; columns ``runs`` (number of jobs), ``seeds`` and, per case metric,
        ``<case>.<metric>.mean``, ``.ci95`` and ``.count``.
    """
    frame = _metric_frame(jobs)
    frame = frame.dropna(subset=[k for k in keys], how="any")
    rows = []
    for values, group in frame.groupby(list(keys), sort=True, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        row = dict(zip(keys, values, strict=True))
        row["runs"] = len(group)
        seeds = sorted({int(s) for s in group[SEED].dropna()}) if SEED in group else []
        row["seeds"] = seed_ranges(seeds)
        for case in cases_of(jobs):
            for metric in metrics_of(jobs, case):
                col = group[f"{case}.{metric}"].astype(float)
                row[f"{case}.{metric}.mean"] = float(col.mean()) if col.notna().any() else np.nan
                row[f"{case}.{metric}.ci95"] = ci95(col)
                row[f"{case}.{metric}.count"] = int(col.notna().sum())
        rows.append(row)
    if not rows:
        return pd.DataFrame(columns=[*keys, "runs"]).set_index(list(keys))
    return pd.DataFrame(rows).set_index(list(keys))


def seed_ranges(seeds) -> str:
    """Sorted integers as runs of consecutive values: ``[0, 1, 2, 5, 7, 8]`` -> ``"0-2 5 7-8"``."""
    parts, seeds = [], sorted(seeds)
    start = 0
    for i in range(1, len(seeds) + 1):
        if i == len(seeds) or seeds[i] != seeds[i - 1] + 1:
            first, last = seeds[start], seeds[i - 1]
            parts.append(str(first) if first == last else f"{first}-{last}")
            start = i
    return " ".join(parts)


def repeats(jobs) -> bool:
    """Whether some jobs differ only in their seed."""
    keys = [k for k in factor_columns_of(jobs) if k != SEED]
    frame = jobs[jobs["status"] != "unreadable"]
    if frame.empty:
        return False
    return bool(frame.astype({k: str for k in keys}).groupby(keys).size().max() > 1)


def summary_table(jobs):
    """Mean ± 95 % CI over the seeds, one row per combination of the other factors; None when no
    seed repeats.

    Returns
    -------
    (numeric, display) : (DataFrame, DataFrame) or None
        ``numeric`` as :func:`aggregate`; ``display`` with one ``mean ± ci`` text cell per metric.
    """
    if not repeats(jobs):
        return None
    varying = varying_factors(jobs)
    keys = [k for k in factor_columns_of(jobs) if k != SEED and k in varying]
    keys = keys or [k for k in (HORIZON, ORDER) if k in jobs]
    numeric = aggregate(jobs, keys)
    display = numeric[["runs", "seeds"]].copy()
    for case in cases_of(jobs):
        for metric in metrics_of(jobs, case):
            mean = numeric[f"{case}.{metric}.mean"]
            ci = numeric[f"{case}.{metric}.ci95"]
            display[f"{case}.{metric}"] = [_pm(m, c) for m, c in zip(mean, ci, strict=True)]
    return numeric, display


def _pm(mean, ci):
    """``mean ± ci`` with 4 and 2 significant digits; a CI below the mean's last shown digit
    (round-off, such as 150.4 ± 5.7e-15 for a case that ignores the seed) shows as 0."""
    if not np.isfinite(mean):
        return ""
    if not np.isfinite(ci):
        return f"{mean:.4g}"
    if mean != 0 and ci < 0.5 * 10.0 ** (math.floor(math.log10(abs(mean))) - 3):
        ci = 0.0
    return f"{mean:.4g} ± {ci:.2g}"


@dataclass
class Pivot:
    """One metric of one case over N (rows) × n (columns), within one group of other factors.

    Attributes
    ----------
    group : dict
        The values of the other varying factors, ``{}`` when there are none.
    case, metric : str
    mean, ci, count : pandas.DataFrame
        Index ``horizon``, columns ``model.order``.
    """

    group: dict
    case: str
    metric: str
    mean: pd.DataFrame
    ci: pd.DataFrame
    count: pd.DataFrame = field(default=None)

    @property
    def suffix(self) -> str:
        return group_suffix(self.group)

    @property
    def replicated(self) -> bool:
        return bool((self.count.fillna(0).to_numpy() > 1).any())

    def table(self, which="mean") -> pd.DataFrame:
        """``mean``, ``ci`` or ``count`` as numbers, with ``N=…`` rows and ``n=…`` columns."""
        return _labelled(getattr(self, which).astype(float))

    def display(self) -> pd.DataFrame:
        """``mean ± ci`` text cells (``mean`` alone where there is one run), ``N \\ n`` labels."""
        out = self.mean.copy().astype(object)
        for i in range(out.shape[0]):
            for j in range(out.shape[1]):
                out.iat[i, j] = _pm(self.mean.iat[i, j], self.ci.iat[i, j])
        return _labelled(out)


def _labelled(frame):
    out = frame.copy()
    out.index = [f"N={v}" for v in out.index]
    out.index.name = "N \\ n"
    out.columns = [f"n={v}" for v in out.columns]
    return out


def group_suffix(group) -> str:
    """``{"disturbance": "paper"}`` → ``"_disturbance=paper"`` (safe as a file name part)."""
    text = "".join(f"_{k}={v}" for k, v in group.items())
    return re.sub(r"[^A-Za-z0-9_.=+-]", "-", text)


def _groups(jobs):
    """(group dict, rows) per combination of the varying factors other than N and n."""
    frame = _metric_frame(jobs)
    keys = [k for k in varying_factors(jobs) if k not in (HORIZON, ORDER)]
    frame = frame.dropna(subset=[k for k in (HORIZON, ORDER) if k in frame])
    if not keys:
        yield {}, frame
        return
    strings = frame[keys].astype(str)
    for values, part in strings.groupby(keys, sort=True):
        values = values if isinstance(values, tuple) else (values,)
        yield dict(zip(keys, values, strict=True)), frame.loc[part.index]


def pivots(jobs) -> list[Pivot]:
    """Every case metric over N × n, one set per group of the other varying factors, for the
    groups in which N or n takes at least two values."""
    out = []
    if HORIZON not in jobs or ORDER not in jobs:
        return out
    for group, frame in _groups(jobs):
        if frame[HORIZON].nunique() < 2 and frame[ORDER].nunique() < 2:
            continue
        for case in cases_of(jobs):
            for metric in metrics_of(jobs, case):
                col = f"{case}.{metric}"
                sub = frame[[HORIZON, ORDER, col]].astype({col: float})
                if sub[col].notna().sum() == 0:
                    continue
                grouped = sub.groupby([HORIZON, ORDER])[col]
                mean = grouped.mean().unstack(ORDER)
                ci = grouped.apply(ci95).unstack(ORDER).reindex_like(mean)
                count = grouped.count().unstack(ORDER).reindex_like(mean)
                out.append(Pivot(group, case, metric, mean, ci, count))
    return out


# --------------------------------------------------------------------------------------------
# figures


def metric_label(metric, units) -> str:
    """``"RMS tracking error [m]"`` for a metric and the sweep's output/input units."""
    label, key = METRICS[metric]
    unit = units.get(key, key)
    unit = "-" if unit in ("1", "") else unit
    return f"{label} [{unit}]"


def sweep_figures(jobs, units=None, table=None):
    """Each metric against N (one line per n) and against n (one line per N), one panel per case,
    and a heat map over N × n, wherever the sweep spans them.

    Parameters
    ----------
    jobs : pandas.DataFrame
        From :func:`jobs_table`.
    units : dict, optional
        ``{"output": "m", "input": "rad"}``, the units of the tracking error and the correction.
    table : list of Pivot, optional
        :func:`pivots` of ``jobs``, when the caller has them already.

    Returns
    -------
    list of (name, title, Figure)
        Names ``sweep_<metric>_vs_horizon``, ``sweep_<metric>_vs_order``,
        ``sweep_<metric>_heatmap``, with a group suffix when other factors vary. Each line's data
        are the pivot's means (label ``n = 4`` / ``N = 2``); the 95 % CI, where seeds repeat, is
        drawn as vertical bars.
    """
    units = {"output": "m", "input": "rad", **(units or {})}
    table = pivots(jobs) if table is None else table
    out = []
    by_metric = {}
    for p in table:
        by_metric.setdefault((p.suffix, p.metric), []).append(p)
    for (suffix, metric), panels in by_metric.items():
        panels = [p for p in panels if p.mean.notna().to_numpy().any()]
        if not panels:
            continue
        label = metric_label(metric, units)
        name = label.split(" [")[0]
        shown = [_drop_empty(p.mean, p.ci)[0] for p in panels]
        spans_n = max(len(m.index) for m in shown) >= 2
        spans_order = max(len(m.columns) for m in shown) >= 2
        group_text = ", ".join(f"{k} = {v}" for k, v in panels[0].group.items())
        where = f" ({group_text})" if group_text else ""
        if spans_n:
            title = f"{name} against the prediction horizon N{where}"
            fig = _against(panels, title, label, axis="N")
            out.append((f"sweep_{metric}_vs_horizon{suffix}", title, fig))
        if spans_order:
            title = f"{name} against the model order n{where}"
            fig = _against(panels, title, label, axis="n")
            out.append((f"sweep_{metric}_vs_order{suffix}", title, fig))
        if spans_n and spans_order:
            title = f"{name} over N × n{where}"
            out.append((f"sweep_{metric}_heatmap{suffix}", title, _heatmap(panels, title, label)))
    return out


def _size(panels):
    return (6.4, 3.6) if len(panels) <= 2 else (9.6, 3.6)


MIN_SPAN = 0.02
"""Smallest span of a sweep figure's value scale (a panel's y axis, a heat map's colours), relative
to the largest value shown."""


def _span_at_least(lo, hi, values, rel=MIN_SPAN):
    """``(lo, hi)``, widened about the middle of ``values`` to at least ``rel`` × max ``|values|``.

    A case that the swept factor hardly touches (the open loop against N: 7.5382 m and 7.5384 m)
    would otherwise fill an axis or a colour scale with differences far below the metric's size.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    need = rel * float(np.max(np.abs(v))) if v.size else 0.0
    if hi - lo >= need:
        return lo, hi
    mid = 0.5 * (float(v.min()) + float(v.max()))
    return mid - 0.5 * need, mid + 0.5 * need


def _against(panels, title, label, axis):
    fig, axes = new_figure(title, 1, len(panels), figsize=_size(panels))
    axes = np.atleast_1d(axes).ravel()
    for ax, p in zip(axes, panels, strict=True):
        mean, ci = _drop_empty(p.mean, p.ci)
        mean, ci = (mean, ci) if axis == "N" else (mean.T, ci.T)
        x = np.asarray(mean.index, dtype=float)
        shown = []
        for col in mean.columns:
            y = mean[col].to_numpy(dtype=float)
            other = "n" if axis == "N" else "N"
            (line,) = ax.plot(x, y, marker="o", markersize=3.5, label=f"{other} = {col}")
            half = ci[col].to_numpy(dtype=float)
            ok = np.isfinite(half) & np.isfinite(y)
            if ok.any():
                ax.vlines(x[ok], (y - half)[ok], (y + half)[ok], color=line.get_color(), lw=1.0)
            shown += [y, (y - half)[ok], (y + half)[ok]]
        ax.set_ylim(*_span_at_least(*ax.get_ylim(), np.concatenate(shown)))
        ax.set_title(p.case, fontsize=9)
        ax.set_xlabel("prediction horizon N" if axis == "N" else "model order n")
        ax.set_xticks(x)
        ax.set_xticklabels([f"{v:g}" for v in x])
        if ax is axes[0]:
            ax.set_ylabel(label)
        ax.legend(loc="best", fontsize=8)
    return fig


def _drop_empty(mean, ci):
    """``mean`` and ``ci`` without the rows and columns in which ``mean`` has no value (jobs that
    produced no metric at all, e.g. a run that raised)."""
    rows = mean.notna().any(axis=1)
    cols = mean.notna().any(axis=0)
    return mean.loc[rows, cols], ci.reindex_like(mean).loc[rows, cols]


def _heatmap(panels, title, label):
    fig, axes = new_figure(title, 1, len(panels), figsize=_size(panels))
    axes = np.atleast_1d(axes).ravel()
    for ax, p in zip(axes, panels, strict=True):
        mean, _ = _drop_empty(p.mean, p.ci)
        values = mean.to_numpy(dtype=float)
        finite = values[np.isfinite(values)]
        vmin, vmax = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
        vmin, vmax = _span_at_least(vmin, vmax, finite)
        image = ax.imshow(
            values, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax
        )
        ax.grid(False)
        ax.set_xticks(range(values.shape[1]))
        ax.set_xticklabels([str(c) for c in mean.columns])
        ax.set_yticks(range(values.shape[0]))
        ax.set_yticklabels([str(i) for i in mean.index])
        ax.set_xlabel("model order n")
        if ax is axes[0]:
            ax.set_ylabel("prediction horizon N")
        ax.set_title(p.case, fontsize=9)
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                if np.isfinite(values[i, j]):
                    r, g, b, _ = image.cmap(image.norm(values[i, j]))
                    color = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
                    ax.text(j, i, f"{values[i, j]:.3g}", ha="center", va="center",
                            fontsize=8, color=color)  # fmt: skip
        bar = fig.colorbar(image, ax=ax, label=label if ax is axes[-1] else None)
        bar.ax.ticklabel_format(useOffset=False)
    return fig
