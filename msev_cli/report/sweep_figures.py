"""Figures of a sweep: each metric against the prediction horizon N (one line per model order n)
and against n (one line per N), one panel per case, with the 95 % confidence intervals where seeds
repeat, and a heat map over N × n; drawn from the pivots of :mod:`~msev_cli.report.sweep_aggregation`.

A case has a panel in the figures of the metrics it has (a model-free case none in those of the
time-constant agreement).
"""

from __future__ import annotations

import numpy as np

from .figures import new_figure
from .log_values import METRICS
from .sweep_aggregation import pivots

__all__ = ["MIN_SPAN", "sweep_figures"]


def _metric_label(metric, units) -> str:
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
        From :func:`~msev_cli.report.sweep_factors.jobs_table`.
    units : dict, optional
        ``{"output": "m", "input": "rad"}``, the units of the tracking error and the correction.
    table : list of Pivot, optional
        :func:`~msev_cli.report.sweep_aggregation.pivots` of ``jobs``, when the caller has them.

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
        label = _metric_label(metric, units)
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
