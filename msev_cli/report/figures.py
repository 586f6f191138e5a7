"""The paper's figures 3–17, one function per figure, each drawn from one log and returned as a
:class:`matplotlib.figure.Figure` (no pyplot state), so that a test or a notebook can read the
plotted data back from its Axes.

Every figure is 6.4 × 3.6 in (960 × 540 px at the PNG resolution of 150 dpi), labelled with its axis
(the sample k) and units. Its caption (the paper's, and what msev adds, such as how often Δu was
clipped) is :func:`caption` of the figure; it is drawn into the figure as a title only on request
(``fig09(log, titles=True)``, :func:`add_title`): a paper sets its captions itself, and the report
shows them in ``index.html`` and ``tables/figures.csv``. Legends sit above the axes, outside them,
so that they never cover data. :data:`FIGURES` lists the figures with the run each one needs;
:func:`select` picks that run from a set of logs.

Spelling: the captions follow the paper's wording in msev's British spelling ("linearised"; the
paper prints "linearized"), like every other text of the report.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from ..metrics import BURN_IN
from .log_values import clip_summary, config_get, disturbance_kind, model_order

__all__ = [
    "DENSE_CLIPPING",
    "DPI",
    "FIGSIZE",
    "FIGURES",
    "FIGURES_BY_NUMBER",
    "ROW_GROUPS",
    "STYLE",
    "FigureSpec",
    "MissingData",
    "add_note",
    "add_title",
    "caption",
    "legend_above",
    "new_figure",
    "select",
    *[f"fig{n:02d}" for n in range(3, 18)],
]

FIGSIZE = (6.4, 3.6)
"""Size of every figure, inches."""

DPI = 150
"""Resolution of the PNG files."""

STYLE = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "axes.grid": True,
    "axes.formatter.useoffset": False,  # tick labels show the values, not "+7.538" and residues
    "grid.alpha": 0.35,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.0,
    "axes.prop_cycle": matplotlib.cycler(
        color=["#1f4e79", "#c0392b", "#2e8b57", "#8e44ad", "#d35400", "#555555"]
    ),
    "svg.hashsalt": "msev",
    "svg.fonttype": "none",
    "pdf.fonttype": 42,
}
"""Matplotlib settings of every figure (applied with ``matplotlib.rc_context``)."""

ORDINALS = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth", 6: "sixth"}

DENSE_CLIPPING = 0.2
"""Fraction of clipped steps from which a correction figure draws Δu as a thin line under its
running mean: a signal that jumps between the bounds at most steps is otherwise a solid band."""

LEGEND_CHARS = 72
"""Characters (labels, and four per handle) that a legend row above a paper figure holds."""

TITLE_WIDTH = 84
"""Characters per line of a title drawn into a figure."""


class MissingData(Exception):
    """A log lacks the data a figure needs."""


def new_figure(title, nrows=1, ncols=1, figsize=FIGSIZE):
    """A constrained-layout Figure with ``nrows × ncols`` Axes, captioned ``title``.

    The caption is kept as the figure's label (:func:`caption`), not drawn; :func:`add_title`
    draws it.

    Parameters
    ----------
    title : str
        The caption.
    nrows, ncols : int
    figsize : (float, float)
        Inches.

    Returns
    -------
    (Figure, ndarray of Axes) or (Figure, Axes) when there is one Axes.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=figsize, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False)
    fig.set_label(title)
    return fig, (axes[0, 0] if axes.size == 1 else axes)


def caption(fig) -> str:
    """The caption of a figure of the report: its title and any notes (:func:`add_note`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure made by :func:`new_figure`.

    Returns
    -------
    str
    """
    return fig.get_label()


def add_note(fig, note):
    """Append the sentence ``note`` to the caption of ``fig`` (after a full stop).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    note : str
    """
    text = caption(fig).rstrip()
    if text and not text.endswith((".", "!", "?")):
        text += "."
    fig.set_label(f"{text} {note}".strip())


def add_title(fig):
    """Draw the caption of ``fig`` into it as its title (wrapped at :data:`TITLE_WIDTH`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``.
    """
    with matplotlib.rc_context(STYLE):
        fig.suptitle(
            textwrap.fill(caption(fig), TITLE_WIDTH, break_on_hyphens=False),
            fontsize=STYLE["axes.titlesize"],
        )
    return fig


def legend_above(ax, ncol=None, **kwargs):
    """A legend of ``ax`` above the axes, outside them, so that it covers no data.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    ncol : int, optional
        Columns; by default one row when the labels fit :data:`LEGEND_CHARS`, else two rows.
    **kwargs
        Passed to :meth:`matplotlib.axes.Axes.legend`.

    Returns
    -------
    matplotlib.legend.Legend or None
        None when ``ax`` has no labelled artist.
    """
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    if ncol is None:  # one row if the labels fit the width of a paper figure, else two
        chars = sum(len(text) + 4 for text in labels)
        ncol = len(handles) if chars <= LEGEND_CHARS else -(-len(handles) // 2)
    return ax.legend(
        handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.01), borderaxespad=0.0,
        ncol=ncol, frameon=False, handlelength=1.8, columnspacing=1.2, **kwargs,
    )  # fmt: skip


def _styled(draw):
    """Run a figure function inside the report's matplotlib style; ``titles=True`` draws its
    caption as the title."""

    def wrapper(log, titles=False):
        with matplotlib.rc_context(STYLE):
            fig = draw(log)
        return add_title(fig) if titles else fig

    wrapper.__name__, wrapper.__doc__ = draw.__name__, draw.__doc__
    wrapper.__wrapped__ = draw
    return wrapper


# --------------------------------------------------------------------------------------------
# reading a log


def _need(log, *paths):
    missing = [p for p in paths if p not in log]
    if missing:
        raise MissingData(f"{log.path}: no /{', /'.join(missing)}")
    return [np.asarray(log[p], dtype=float) for p in paths]


def _nominal_horizon(log):
    """The horizon N of a log's ``/nominal`` (its ``horizon`` attribute, else the config's)."""
    value = log.group_attrs.get("nominal", {}).get("horizon", log.config.get("horizon"))
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


def _has_nominal(log) -> bool:
    """Whether the log holds a nominal trajectory (``/nominal/x``): an aircraft's, of any plant
    kind that computes one. What a figure draws is decided by such data, not by the kind."""
    return "nominal/x" in log


#: The symbol of the input correction by plant kind (the log's ``plant_kind``): the elevator of the
#: aircraft kinds; Δu, the paper's generic input, for the linear test plant and any other kind.
_INPUT_SYMBOL = {"aircraft": r"$\delta_E$", "jsbsim": r"$\delta_E$"}


def _input_symbol(log) -> str:
    return _INPUT_SYMBOL.get(log.plant_kind, r"$\Delta u$")


def _unit_text(log, path, default):
    units = log.units.get(path, default)
    return "-" if units in ("1", "", None) else str(units)


def _samples(n):
    return np.arange(n, dtype=float)


def _check_nominal(log, horizon):
    got = _nominal_horizon(log)
    if got != horizon:
        raise MissingData(f"{log.path}: /nominal has horizon {got}, not {horizon}")


# --------------------------------------------------------------------------------------------
# figures 3–8: the nominal trajectory and control


@_styled
def fig03(log):
    """Figure 3: the nominal trajectory in the vertical plane, as the altitude h = −Z_nom (NED's Z
    points down) against X, upwards."""
    x, z_nom = _need(log, "nominal/x", "nominal/z_desired")
    fig, ax = new_figure(FIGURES_BY_NUMBER[3].caption)
    ax.plot(x[:, 9], -z_nom, label="nominal trajectory $h^{nom} = -Z^{nom}$")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("altitude h = −Z [m]")
    return fig


def _nominal_control(log, number):
    _check_nominal(log, FIGURES_BY_NUMBER[number].horizon)
    (u,) = _need(log, "nominal/u")
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    ax.plot(_samples(u.shape[0]), u[:, 1], drawstyle="steps-post", label=r"$\delta_E^{nom}$")
    ax.set_xlabel("sample")
    # rad on msev's aircraft; JSBSim's normalised command (−1…1) has no unit
    ax.set_ylabel(rf"$\delta_E$ [{_unit_text(log, 'nominal/u', 'rad')}]")
    return fig


def _deflection(log, number):
    _check_nominal(log, FIGURES_BY_NUMBER[number].horizon)
    (d,) = _need(log, "nominal/deflection")
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    ax.plot(_samples(d.size), d, label=r"$Z - Z^{nom}$")
    ax.set_xlabel("sample")
    ax.set_ylabel("deflection [m]")
    return fig


@_styled
def fig04(log):
    """Figure 4: the nominal elevator δE for the horizon N = 2."""
    return _nominal_control(log, 4)


@_styled
def fig05(log):
    """Figure 5: the nominal elevator δE for the horizon N = 20."""
    return _nominal_control(log, 5)


@_styled
def fig06(log):
    """Figure 6: the deflection Z − Z_nom of the nominal flight for N = 2."""
    return _deflection(log, 6)


@_styled
def fig07(log):
    """Figure 7: the deflection Z − Z_nom of the nominal flight for N = 20."""
    return _deflection(log, 7)


@_styled
def fig08(log):
    """Figure 8: the nominal elevator δE for the chosen horizon N = 4."""
    return _nominal_control(log, 8)


# --------------------------------------------------------------------------------------------
# figures 9–17: the closed loop


def _tracking_error(log, number, case):
    path = f"cases/{case}/tracking_error"
    (e,) = _need(log, path)
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    ax.plot(_samples(e.size), e, label=f"{case}")
    ax.set_xlabel("sample")
    ax.set_ylabel(f"tracking error [{_unit_text(log, path, 'm')}]")
    return fig


def _running_mean(values, width):
    """Centred mean of ``values`` over ``width`` samples (fewer at the ends); NaN where none of
    them is finite."""
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    kernel = np.ones(width)
    total = np.convolve(np.where(ok, v, 0.0), kernel, mode="same")
    count = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.where(count > 0, count, 1.0), np.nan)


def _correction(log, number, case):
    """The correction Δu of ``case``. Where it was clipped: the bounds ±du_max dashed, and the
    share of clipped steps in the legend and the caption. Where at least
    :data:`DENSE_CLIPPING` of the steps were clipped: Δu as dots (the clipped ones lie on the
    bounds) under its running mean, instead of a line that jumps between the bounds."""
    path = f"cases/{case}/du"
    (du,) = _need(log, path)
    unit = _unit_text(log, path, "rad")
    bound, clips, steps = clip_summary(log, case)
    fraction = clips / steps if clips and steps else 0.0
    dense = fraction >= DENSE_CLIPPING
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    k = _samples(du.size)
    if dense:
        ax.plot(k, du, ls="none", marker=".", ms=2.5, mew=0, alpha=0.7, zorder=3,
                label=f"Δu(k), {case}")  # fmt: skip
        width = max(5, (steps // 40) | 1)
        ax.plot(k, _running_mean(du, width), lw=1.3, color="#d35400", zorder=4,
                label=f"mean over {width} samples")  # fmt: skip
    else:
        ax.plot(k, du, label=f"{case}")
    finite = np.abs(du[np.isfinite(du)])
    reached = bool(finite.size) and bound is not None and finite.max() >= 0.5 * bound
    if bound is not None and (clips or reached):
        share = f", clipped on {100 * fraction:.3g} % of steps" if clips else ""
        style = {"color": "0.45", "ls": "--", "lw": 0.8, "zorder": 2}
        ax.axhline(bound, label=f"bounds ±{bound:.4g} {unit}{share}", **style)
        ax.axhline(-bound, label="_bound", **style)
        top = 1.12 * max(bound, float(finite.max()))
        ax.set_ylim(-top, top)
    if clips:
        at = f" at ±{bound:.4g} {unit} (dashed)" if bound is not None else ""
        add_note(fig, f"Δu clipped{at} on {clips} of {steps} steps ({100 * fraction:.3g} %).")
    ax.set_xlabel("sample")
    ax.set_ylabel(f"correction {_input_symbol(log)} [{unit}]")
    if len(ax.get_legend_handles_labels()[0]) > 1:
        legend_above(ax, markerscale=3)
    return fig


@_styled
def fig09(log):
    """Figure 9: tracking error of the adaptive controller."""
    return _tracking_error(log, 9, "adaptive")


@_styled
def fig10(log):
    """Figure 10: tracking error of the fixed-parameter controller."""
    return _tracking_error(log, 10, "fixed")


@_styled
def fig11(log):
    """Figure 11: input correction Δu of the adaptive controller."""
    return _correction(log, 11, "adaptive")


@_styled
def fig12(log):
    """Figure 12: input correction Δu of the fixed-parameter controller."""
    return _correction(log, 12, "fixed")


def _after_burn_in(ax, series, log_scale=False):
    """Set the y range of ``ax`` from ``series`` after the burn-in (the first
    :data:`msev_cli.metrics.BURN_IN` of the run, as the time-constant agreement leaves out) and
    shade that transient, whose values are drawn but may leave the frame: how far they go is
    written at the frame's edge. Returns the first sample after the burn-in."""
    length = max(len(s) for s in series)
    start = int(BURN_IN * length)
    late = np.concatenate([np.asarray(s, dtype=float)[start:] for s in series])
    late = late[np.isfinite(late) & ((late > 0) if log_scale else True)]
    early = np.concatenate([np.asarray(s, dtype=float)[:start] for s in series])
    early = early[np.isfinite(early) & ((early > 0) if log_scale else True)]
    if start == 0 or late.size == 0:
        return start
    lo, hi = float(late.min()), float(late.max())
    if log_scale:
        pad = 10 ** (0.06 * max(np.log10(hi / lo), 0.1))
        lo, hi = lo / pad, hi * pad
    else:
        pad = 0.06 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-12)
        lo, hi = lo - pad, hi + pad
    ax.set_ylim(lo, hi)
    ax.axvspan(-0.5, start - 0.5, color="0.5", alpha=0.15, lw=0, zorder=0,
               label=f"transient, k < {start} ({BURN_IN * 100:g} % of the run)")  # fmt: skip
    marks = dict(transform=ax.get_xaxis_transform(), fontsize=8, color="0.2", ha="left",
                 bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1.5},
                 zorder=5)  # fmt: skip
    if early.size and early.max() > hi:
        ax.text(start * 0.04, 0.97, f"↑ to {early.max():.3g}", va="top", **marks)
    if early.size and early.min() < lo:
        ax.text(start * 0.04, 0.03, f"↓ to {early.min():.3g}", va="bottom", **marks)
    return start


@_styled
def fig13(log):
    """Figure 13: the estimates â₁ … âₙ of the polynomial A (adaptive case), one line each; the y
    range is that of the estimates after the burn-in, the transient before it shaded."""
    (theta,) = _need(log, "cases/adaptive/theta")
    theta = np.atleast_2d(theta)
    n = model_order(log, theta)
    if n is None:
        order = config_get(log.config, "model.order")
        raise MissingData(
            f"{log.path}: /cases/adaptive/theta has {theta.shape[1]} columns, "
            f"not 3n for model.order = {order}"
        )
    fig, ax = new_figure(FIGURES_BY_NUMBER[13].caption)
    k = _samples(theta.shape[0])
    for i in range(n):
        ax.plot(k, theta[:, i], label=rf"$\hat{{a}}_{{{i + 1}}}$")
    _after_burn_in(ax, [theta[:, i] for i in range(n)])
    ax.set_xlabel("sample")
    ax.set_ylabel(r"estimated $a_i$ [-]")
    legend_above(ax, ncol=min(n + 1, 7))
    return fig


def _finite_or_nan(values):
    values = np.array(values, dtype=float)
    values[~np.isfinite(values)] = np.nan
    return values


@_styled
def fig14(log):
    """Figure 14: dominant time constant of the 12th-order model linearised along the nominal
    trajectory (solid) and of the adaptive case's estimated ARMAX model (dashed). Non-finite values
    (no stable real dominant pole) are gaps. The y range is that of the values after the burn-in
    (the transient before it shaded); the y axis is logarithmic when those values are positive
    and span more than two decades."""
    tau_lin, tau_hat = _need(log, "linearization/time_constant", "cases/adaptive/time_constant")
    tau_lin, tau_hat = _finite_or_nan(tau_lin), _finite_or_nan(tau_hat)
    theta = log.data.get("cases/adaptive/theta")
    n = model_order(log, None if theta is None else np.atleast_2d(theta))
    word = ORDINALS.get(n, f"order-{n}") if n else "estimated"
    text = FIGURES_BY_NUMBER[14].caption.replace("fourth-order", f"{word}-order")
    fig, ax = new_figure(text)
    ax.plot(_samples(tau_lin.size), tau_lin, "-", label="linearised 12th-order model")
    ax.plot(_samples(tau_hat.size), tau_hat, "--", label=f"ARMAX model, n = {n}")
    ax.set_xlabel("sample")
    ax.set_ylabel("time constant [s]")
    start = int(BURN_IN * max(tau_lin.size, tau_hat.size))
    late = np.concatenate([tau_lin[start:], tau_hat[start:]])
    late = late[np.isfinite(late)]
    log_scale = bool(late.size and late.min() > 0 and late.max() / late.min() > 100)
    if log_scale:
        ax.set_yscale("log")
    _after_burn_in(ax, [tau_lin, tau_hat], log_scale=log_scale)
    legend_above(ax)
    return fig


@_styled
def fig15(log):
    """Figure 15: the turbulence velocity v (body y axis) against the sample."""
    (gust,) = _need(log, "disturbance/gust")
    gust = np.atleast_2d(gust)
    fig, ax = new_figure(FIGURES_BY_NUMBER[15].caption)
    ax.plot(_samples(gust.shape[0]), gust[:, 1], label="$v_g$")
    ax.set_xlabel("sample")
    ax.set_ylabel("v [m/s]")
    return fig


@_styled
def fig16(log):
    """Figure 16: tracking error of the adaptive controller with turbulence."""
    if disturbance_kind(log) == "none":
        raise MissingData(f"{log.path}: a run without turbulence")
    return _tracking_error(log, 16, "adaptive")


@_styled
def fig17(log):
    """Figure 17: input correction of the adaptive controller with turbulence."""
    if disturbance_kind(log) == "none":
        raise MissingData(f"{log.path}: a run without turbulence")
    return _correction(log, 17, "adaptive")


# --------------------------------------------------------------------------------------------
# the registry


@dataclass(frozen=True)
class FigureSpec:
    """One paper figure.

    Attributes
    ----------
    number : int
    slug : str
        File name ``figNN_<slug>.<format>``.
    caption : str
        The paper's caption (in msev's spelling); the figure's caption adds notes to it.
    draw : callable
        ``draw(log) -> Figure``.
    needs : str
        Which run provides it, for the line printed when no log does.
    accepts : callable
        ``accepts(log) -> bool``: whether a log has what ``draw`` needs.
    case : str or None
        The case it plots, if any.
    horizon : int or None
        The prediction horizon N of the nominal control it shows (figures 4–8).
    """

    number: int
    slug: str
    caption: str
    draw: Callable
    needs: str
    accepts: Callable
    case: str | None = None
    horizon: int | None = None

    @property
    def name(self) -> str:
        return f"fig{self.number:02d}_{self.slug}"

    def missing(self, logs) -> str:
        """The line printed when no log of ``logs`` provides the figure."""
        line = f"fig{self.number:02d} needs {self.needs}"
        if self.horizon is None:
            return line
        # runs of this horizon that flew their cases without a nominal trajectory (their plant
        # computes none), as opposed to runs that failed before it
        plain = [log for log in logs if log.cases and not _has_nominal(log)]
        kinds = sorted(
            {log.plant_kind or "?" for log in plain if log.config.get("horizon") == self.horizon}
        )
        if kinds:
            runs = ", ".join(f"plant={kind}" for kind in kinds)
            line += f" (an aircraft run: {runs} runs have no /nominal)"
        return line


def _nominal_figure(number, slug, caption, draw, horizon, path):
    """The spec row of a figure of the nominal control for the horizon N = ``horizon``, drawn
    from ``path``: its ``needs`` and ``accepts`` follow from the horizon."""
    return (number, slug, caption, draw, f"a run with horizon={horizon}",
            lambda log: path in log and _nominal_horizon(log) == horizon, None, horizon)  # fmt: skip


def _calm(*paths):
    return lambda log: disturbance_kind(log) == "none" and all(p in log for p in paths)


def _turbulent(*paths):
    return lambda log: disturbance_kind(log) != "none" and all(p in log for p in paths)


_NOMINAL = "nominal/x", "nominal/z_desired"
_SPECS = [
    (3, "nominal_trajectory", "Figure 3. Nominal trajectory", fig03,
     "an aircraft run (a log with /nominal)", lambda log: all(p in log for p in _NOMINAL), None),
    _nominal_figure(4, "nominal_control_n2",
                    "Figure 4. Control signal for prediction horizon, N = 2", fig04, 2, "nominal/u"),
    _nominal_figure(5, "nominal_control_n20",
                    "Figure 5. Control signal for the prediction horizon, N = 20", fig05, 20,
                    "nominal/u"),
    _nominal_figure(6, "deflection_n2",
                    "Figure 6. Deflection from the nominal trajectory for the prediction horizon, "
                    "N = 2", fig06, 2, "nominal/deflection"),
    _nominal_figure(7, "deflection_n20",
                    "Figure 7. Deflection from the nominal trajectory for the prediction horizon, "
                    "N = 20", fig07, 20, "nominal/deflection"),
    _nominal_figure(8, "nominal_control_n4",
                    "Figure 8. Nominal control for the prediction horizon, N = 4", fig08, 4,
                    "nominal/u"),
    (9, "tracking_error_adaptive",
     "Figure 9. Errors in tracking the nominal state trajectory for the adaptive controller",
     fig09, "a run with disturbance=none and the adaptive case",
     _calm("cases/adaptive/tracking_error"), "adaptive"),
    (10, "tracking_error_fixed",
     "Figure 10. Errors in tracking the nominal state trajectory for the fixed controller",
     fig10, "a run with disturbance=none and the fixed case",
     _calm("cases/fixed/tracking_error"), "fixed"),
    (11, "correction_adaptive",
     "Figure 11. Correction of the input sequence for the adaptive controller", fig11,
     "a run with disturbance=none and the adaptive case", _calm("cases/adaptive/du"),
     "adaptive"),
    (12, "correction_fixed",
     "Figure 12. Correction of the input sequence for the fixed controller", fig12,
     "a run with disturbance=none and the fixed case", _calm("cases/fixed/du"), "fixed"),
    (13, "estimated_a", "Figure 13. Estimated parameters of the polynomial A", fig13,
     "a run with disturbance=none and the adaptive case", _calm("cases/adaptive/theta"),
     "adaptive"),
    (14, "time_constants",
     "Figure 14. Time constant histories: linearised 12th-order model (solid) versus the "
     "fourth-order ARMAX model (dashed)", fig14,
     "an aircraft run with disturbance=none and the adaptive case (with /linearization)",
     _calm("linearization/time_constant", "cases/adaptive/time_constant"), "adaptive"),
    (15, "turbulence_v", "Figure 15. Air turbulence velocity versus sample", fig15,
     "a run with turbulence (disturbance=paper)", _turbulent("disturbance/gust"), None),
    (16, "tracking_error_turbulence",
     "Figure 16. Errors in tracking the nominal state trajectory in the presence of "
     "air-turbulence signals", fig16,
     "a run with turbulence (disturbance=paper) and the adaptive case",
     _turbulent("cases/adaptive/tracking_error"), "adaptive"),
    (17, "correction_turbulence",
     "Figure 17. Correction of the input sequence in the presence of air-turbulence signals",
     fig17, "a run with turbulence (disturbance=paper) and the adaptive case",
     _turbulent("cases/adaptive/du"), "adaptive"),
]  # fmt: skip

FIGURES = tuple(FigureSpec(*spec) for spec in _SPECS)
"""The paper's figures 3–17 in order."""

FIGURES_BY_NUMBER = {spec.number: spec for spec in FIGURES}

ROW_GROUPS = {4: "nominal_control", 5: "nominal_control", 6: "deflection", 7: "deflection",
              9: "tracking_error", 10: "tracking_error", 11: "correction", 12: "correction"}  # fmt: skip
"""Figures shown side by side on the index page: the same quantity for two horizons (4 and 5,
6 and 7) or for the adaptive and the fixed case (9 and 10, 11 and 12)."""


def _rank(log):
    """Sort key of the logs that can provide a figure: complete runs first, then runs with a
    nominal trajectory (the aircraft), the paper's N = 4 and n = 4, the paper's turbulence
    filter, the smallest seed."""
    order = config_get(log.config, "model.order")
    seed = log.config.get("seed")
    return (
        not log.complete,
        not _has_nominal(log),
        _nominal_horizon(log) != 4,
        order != 4,
        disturbance_kind(log) not in ("none", "paper"),
        seed if isinstance(seed, int) else 1 << 62,
        str(log.path),
    )


def select(spec, logs):
    """The log that figure ``spec`` is drawn from (see :func:`_rank`), or None."""
    candidates = [log for log in logs if spec.accepts(log)]
    return min(candidates, key=_rank) if candidates else None
