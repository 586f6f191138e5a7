"""The paper's figures 3–17, one function per figure, each drawn from one log and returned as a
:class:`matplotlib.figure.Figure` (no pyplot state), so that a test or a notebook can read the
plotted data back from its Axes.

Each figure is labelled with its axis and units, in the style of :mod:`.figure_style`: the sample k,
with the time t = kT in seconds on a second axis below it; a difference of Z (the tracking error
Z − Z_ref, the deflection Z − Z_nom) with its sign convention, Z pointing down (negative: above);
a dimensionless unit as ``[-]`` (:func:`~msev_cli.report.log_values.unit_text`). Its caption is the paper's (:mod:`.figure_registry`), with what msev adds,
such as how often Δu was clipped. This module is also the report's figure namespace: it re-exports
the registry (:data:`FIGURES`, :func:`select`) and the style helpers.
"""

from __future__ import annotations

import numpy as np

from ..metrics import BURN_IN
from .figure_registry import FIGURES, FIGURES_BY_NUMBER, ROW_GROUPS, FigureSpec, select
from .figure_style import (
    DPI,
    FIGSIZE,
    SAMPLE_LABEL,
    STYLE,
    MissingData,
    add_note,
    add_title,
    caption,
    legend_above,
    new_figure,
    styled,
)
from .log_values import (
    clip_summary,
    config_get,
    disturbance_kind,
    input_symbol,
    model_order,
    nominal_horizon,
    output_is_z,
    unit_label,
    unit_text,
    with_unit,
)

__all__ = [
    "DENSE_CLIPPING",
    "DPI",
    "FIGSIZE",
    "FIGURES",
    "FIGURES_BY_NUMBER",
    "ROW_GROUPS",
    "STYLE",
    "Z_SIGN",
    "FigureSpec",
    "MissingData",
    "add_note",
    "add_title",
    "caption",
    "legend_above",
    "new_figure",
    "select",
    "tracking_error_label",
    *[f"fig{n:02d}" for n in range(3, 18)],
]

ORDINALS = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth", 6: "sixth"}

Z_SIGN = "(Z down: negative = above)"
"""The second line of the y label of a difference of Z (NED's Z points down): a negative tracking
error Z − Z_ref is an aircraft above its reference, as a run's start 5 m above the trajectory
shows (−5 m at k = 0)."""

DENSE_CLIPPING = 0.2
"""Fraction of clipped steps from which a correction figure draws Δu as a thin line under its
running mean: a signal that jumps between the bounds at most steps is otherwise a solid band."""


# --------------------------------------------------------------------------------------------
# reading a log


def _need(log, *paths):
    missing = [p for p in paths if p not in log]
    if missing:
        raise MissingData(f"{log.path}: no /{', /'.join(missing)}")
    return [np.asarray(log[p], dtype=float) for p in paths]


def _unit_text(log, path, default):
    return unit_text(log.units.get(path, default))


def _samples(n):
    return np.arange(n, dtype=float)


def _check_nominal(log, horizon):
    got = nominal_horizon(log)
    if got != horizon:
        raise MissingData(f"{log.path}: /nominal has horizon {got}, not {horizon}")


# --------------------------------------------------------------------------------------------
# figures 3–8: the nominal trajectory and control


@styled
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
    ax.set_xlabel(SAMPLE_LABEL)
    # rad on msev's aircraft; JSBSim's normalised command (−1…1) has no unit
    ax.set_ylabel(rf"$\delta_E$ {unit_label(log.units.get('nominal/u', 'rad'))}")
    return fig


def _deflection(log, number):
    _check_nominal(log, FIGURES_BY_NUMBER[number].horizon)
    (d,) = _need(log, "nominal/deflection")
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    ax.plot(_samples(d.size), d, label=r"$Z - Z^{nom}$")
    ax.set_xlabel(SAMPLE_LABEL)
    ax.set_ylabel(f"deflection $Z - Z^{{nom}}$ {unit_label(log.units.get('nominal/deflection', 'm'))}"
                  f"\n{Z_SIGN}")  # fmt: skip
    return fig


@styled
def fig04(log):
    """Figure 4: the nominal elevator δE for the horizon N = 2."""
    return _nominal_control(log, 4)


@styled
def fig05(log):
    """Figure 5: the nominal elevator δE for the horizon N = 20."""
    return _nominal_control(log, 5)


@styled
def fig06(log):
    """Figure 6: the deflection Z − Z_nom of the nominal flight for N = 2."""
    return _deflection(log, 6)


@styled
def fig07(log):
    """Figure 7: the deflection Z − Z_nom of the nominal flight for N = 20."""
    return _deflection(log, 7)


@styled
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
    ax.set_xlabel(SAMPLE_LABEL)
    ax.set_ylabel(tracking_error_label(log, log.units.get(path, "m")))
    return fig


def tracking_error_label(log, units="m", text="tracking error") -> str:
    """The y label of the tracking error of ``log`` (in ``units``): ``tracking error [-]``; for an
    aircraft's, whose output is Z (:func:`~msev_cli.report.log_values.output_is_z`), the
    difference and its sign on a second line: ``tracking error Z − Z_ref [m]`` / :data:`Z_SIGN`."""
    if not output_is_z(log):
        return f"{text} {unit_label(units)}"
    return f"{text} $Z - Z_{{\\mathrm{{ref}}}}$ {unit_label(units)}\n{Z_SIGN}"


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
        ax.axhline(bound, label=f"bounds {with_unit(f'±{bound:.4g}', unit)}{share}", **style)
        ax.axhline(-bound, label="_bound", **style)
        top = 1.12 * max(bound, float(finite.max()))
        ax.set_ylim(-top, top)
    if clips:
        at = f" at {with_unit(f'±{bound:.4g}', unit)} (dashed)" if bound is not None else ""
        add_note(fig, f"Δu clipped{at} on {clips} of {steps} steps ({100 * fraction:.3g} %).")
    ax.set_xlabel(SAMPLE_LABEL)
    ax.set_ylabel(f"correction {input_symbol(log)} {unit_label(unit)}")
    if len(ax.get_legend_handles_labels()[0]) > 1:
        legend_above(ax, markerscale=3)
    return fig


@styled
def fig09(log):
    """Figure 9: tracking error of the adaptive controller."""
    return _tracking_error(log, 9, "adaptive")


@styled
def fig10(log):
    """Figure 10: tracking error of the fixed-parameter controller."""
    return _tracking_error(log, 10, "fixed")


@styled
def fig11(log):
    """Figure 11: input correction Δu of the adaptive controller."""
    return _correction(log, 11, "adaptive")


@styled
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


@styled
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
    ax.set_xlabel(SAMPLE_LABEL)
    ax.set_ylabel(rf"estimated $a_i$ {unit_label(log.units.get('cases/adaptive/theta', '1'))}")
    legend_above(ax, ncol=min(n + 1, 7))
    return fig


def _finite_or_nan(values):
    values = np.array(values, dtype=float)
    values[~np.isfinite(values)] = np.nan
    return values


@styled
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


@styled
def fig15(log):
    """Figure 15: the turbulence velocity v (body y axis) against the sample."""
    (gust,) = _need(log, "disturbance/gust")
    gust = np.atleast_2d(gust)
    fig, ax = new_figure(FIGURES_BY_NUMBER[15].caption)
    ax.plot(_samples(gust.shape[0]), gust[:, 1], label="$v_g$")
    ax.set_xlabel(SAMPLE_LABEL)
    ax.set_ylabel("v [m/s]")
    return fig


@styled
def fig16(log):
    """Figure 16: tracking error of the adaptive controller with turbulence."""
    if disturbance_kind(log) == "none":
        raise MissingData(f"{log.path}: a run without turbulence")
    return _tracking_error(log, 16, "adaptive")


@styled
def fig17(log):
    """Figure 17: input correction of the adaptive controller with turbulence."""
    if disturbance_kind(log) == "none":
        raise MissingData(f"{log.path}: a run without turbulence")
    return _correction(log, 17, "adaptive")
