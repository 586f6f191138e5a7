"""Figures of a sweep: each metric against the prediction horizon N (one line per model order n)
and against n (one line per N), one panel per case, with the 95 % confidence intervals where seeds
repeat, and a heat map over N × n; drawn from the pivots of :mod:`~msev_cli.report.sweep_aggregation`.

A case has a panel in the figures of the metrics it has (a model-free case none in those of the
time-constant agreement).

What the figures promise:

- lines that coincide stay distinguishable: each line has its own marker, open, and the earlier
  lines' markers are larger, so that coinciding points show as nested markers (:data:`MARKERS`),
  and its own dashes (:data:`LINESTYLES`); the caption says so;
- one legend per figure, above the panels and outside them, so that it covers no data;
- a heat map's colour bar runs from the smallest to the largest value shown, no further; a panel
  whose values differ by less than :data:`MIN_SPAN` of their size is a constant field: its cells
  are one neutral colour, with the value written beside the panel instead of a colour bar.
"""

from __future__ import annotations

import numpy as np

from .figure_style import STYLE, add_note, new_figure
from .log_values import METRICS
from .sweep_aggregation import pivots

__all__ = ["CONSTANT_COLOUR", "LINESTYLES", "MARKERS", "MIN_SPAN", "is_constant", "sweep_figures"]

MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">")
"""Markers of the lines of a panel, in the order of the lines (one per n, or one per N)."""

LINESTYLES = ("-", "--", ":", "-.")
"""Line styles of the lines of a panel: a dashed line over a solid one shows both."""

CONSTANT_COLOUR = "#d9d9d9"
"""The colour of every cell of a constant heat-map panel."""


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
    import matplotlib

    with matplotlib.rc_context(STYLE):
        return _sweep_figures(jobs, units, table)


def _sweep_figures(jobs, units, table):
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


def _line_style(j):
    """Line style, marker, size and colour of the ``j``-th line of a panel: distinct markers, open,
    the earlier ones larger, so that lines with the same values show as nested markers, and
    dashes through which an earlier line shows."""
    import matplotlib

    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    return {
        "linestyle": LINESTYLES[j % len(LINESTYLES)],
        "marker": MARKERS[j % len(MARKERS)],
        "markersize": max(3.5, 9.0 - 1.5 * j),
        "markerfacecolor": "none",
        "markeredgewidth": 1.2,
        "linewidth": 1.4,
        "color": colours[j % len(colours)],
    }


def _against(panels, title, label, axis):
    fig, axes = new_figure(title, 1, len(panels), figsize=_size(panels))
    axes = np.atleast_1d(axes).ravel()
    other = "n" if axis == "N" else "N"
    # one style per line label over all panels, so that one legend serves every panel
    keys = []
    for p in panels:
        mean, _ = _drop_empty(p.mean, p.ci)
        keys += [c for c in (mean.columns if axis == "N" else mean.index) if c not in keys]
    keys = sorted(keys)
    for ax, p in zip(axes, panels, strict=True):
        mean, ci = _drop_empty(p.mean, p.ci)
        mean, ci = (mean, ci) if axis == "N" else (mean.T, ci.T)
        x = np.asarray(mean.index, dtype=float)
        shown = []
        for col in mean.columns:
            y = mean[col].to_numpy(dtype=float)
            style = _line_style(keys.index(col))
            (line,) = ax.plot(x, y, label=f"{other} = {col}", **style)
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
    _figure_legend(fig, axes)
    add_note(fig, "Lines with the same values show as nested markers.")
    return fig


def _figure_legend(fig, axes):
    """One legend for all panels, above them (outside every Axes); its entries in label order."""
    entries = {}
    for ax in axes:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(text, handle)
    if not entries:
        return None
    return fig.legend(
        list(entries.values()), list(entries), loc="outside upper center",
        ncol=min(len(entries), 8), fontsize=8, frameon=False, columnspacing=1.5, handlelength=3.5,
    )  # fmt: skip


def is_constant(values, rel=MIN_SPAN) -> bool:
    """Whether a heat-map panel is a constant field.

    Parameters
    ----------
    values : array_like
    rel : float
        Relative spread below which the values count as one.

    Returns
    -------
    bool
        True when the finite ``values`` differ by at most ``rel`` × their largest magnitude (all
        zeros, or no value at all, included).
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return True
    return bool(v.max() - v.min() <= rel * float(np.max(np.abs(v))))


def _drop_empty(mean, ci):
    """``mean`` and ``ci`` without the rows and columns in which ``mean`` has no value (jobs that
    produced no metric at all, e.g. a run that raised)."""
    rows = mean.notna().any(axis=1)
    cols = mean.notna().any(axis=0)
    return mean.loc[rows, cols], ci.reindex_like(mean).loc[rows, cols]


def _heatmap(panels, title, label):
    from matplotlib.colors import ListedColormap

    fig, axes = new_figure(title, 1, len(panels), figsize=_size(panels))
    axes = np.atleast_1d(axes).ravel()
    unit = label.rsplit(" [", 1)[1].rstrip("]") if " [" in label else ""
    unit = "" if unit == "-" else unit
    for ax, p in zip(axes, panels, strict=True):
        mean, _ = _drop_empty(p.mean, p.ci)
        values = mean.to_numpy(dtype=float)
        finite = values[np.isfinite(values)]
        constant = is_constant(finite)
        if constant:  # one colour; the colour scale would only show round-off or widening
            lo = float(finite.min()) if finite.size else 0.0
            hi = float(finite.max()) if finite.size else 0.0
            image = ax.imshow(values, origin="lower", aspect="auto",
                              cmap=ListedColormap([CONSTANT_COLOUR]), vmin=lo - 1, vmax=hi + 1)  # fmt: skip
        else:
            vmin, vmax = float(finite.min()), float(finite.max())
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
        if constant:
            same = f"{lo:.4g}" == f"{hi:.4g}"
            text = (f"constant: {lo:.4g} {unit}" if same
                    else f"constant within {MIN_SPAN:.0%}:\n{lo:.4g} to {hi:.4g} {unit}")  # fmt: skip
            if ax is axes[-1]:  # where the colour bar's label would be
                text = f"{label}\n{text}"
            # beside the panel, where the colour bar would be (a label, not one of its texts)
            side = ax.secondary_yaxis("right")
            side.set_yticks([])
            side.set_ylabel(text.rstrip(), fontsize=8)
            continue
        bar = fig.colorbar(image, ax=ax, label=label if ax is axes[-1] else None)
        bar.ax.ticklabel_format(useOffset=False)
    return fig
