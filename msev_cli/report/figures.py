"""The paper's figures 3–17, one function per figure, each drawn from one log and returned as a
:class:`matplotlib.figure.Figure` (no pyplot state), so that a test or a notebook can read the
plotted data back from its Axes.

Every figure is 6.4 × 3.6 in (960 × 540 px at the PNG resolution of 150 dpi), titled with the
paper's caption and labelled with its axis (the sample k) and units. :data:`FIGURES` lists them with
the run each one needs; :func:`select` picks that run from a set of logs.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from .log_values import config_get, disturbance_kind, model_order

__all__ = [
    "DPI",
    "FIGSIZE",
    "FIGURES",
    "FIGURES_BY_NUMBER",
    "STYLE",
    "FigureSpec",
    "MissingData",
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


class MissingData(Exception):
    """A log lacks the data a figure needs."""


def new_figure(title, nrows=1, ncols=1, figsize=FIGSIZE):
    """A constrained-layout Figure with ``nrows × ncols`` Axes and ``title`` (wrapped).

    Returns
    -------
    (Figure, ndarray of Axes) or (Figure, Axes) when there is one Axes.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=figsize, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False)
        fig.suptitle(
            textwrap.fill(title, 84, break_on_hyphens=False), fontsize=STYLE["axes.titlesize"]
        )
    return fig, (axes[0, 0] if axes.size == 1 else axes)


def _styled(draw):
    """Run a figure function inside the report's matplotlib style."""

    def wrapper(log):
        with matplotlib.rc_context(STYLE):
            return draw(log)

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
    """Figure 3: the nominal trajectory Z_nom against X, in the vertical plane (Z axis inverted,
    so that a climb goes up)."""
    x, z_nom = _need(log, "nominal/x", "nominal/z_desired")
    fig, ax = new_figure(FIGURES_BY_NUMBER[3].caption)
    ax.plot(x[:, 9], z_nom, label="nominal trajectory $Z^{nom}$")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Z [m]")
    ax.invert_yaxis()
    return fig


def _nominal_control(log, number):
    _check_nominal(log, FIGURES_BY_NUMBER[number].horizon)
    (u,) = _need(log, "nominal/u")
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    ax.plot(_samples(u.shape[0]), u[:, 1], drawstyle="steps-post", label=r"$\delta_E^{nom}$")
    ax.set_xlabel("sample")
    ax.set_ylabel(r"$\delta_E$ [rad]")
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


def _correction(log, number, case):
    path = f"cases/{case}/du"
    (du,) = _need(log, path)
    fig, ax = new_figure(FIGURES_BY_NUMBER[number].caption)
    ax.plot(_samples(du.size), du, label=f"{case}")
    ax.set_xlabel("sample")
    ax.set_ylabel(f"correction {_input_symbol(log)} [{_unit_text(log, path, 'rad')}]")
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


@_styled
def fig13(log):
    """Figure 13: the estimates â₁ … âₙ of the polynomial A (adaptive case), one line each."""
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
    ax.set_xlabel("sample")
    ax.set_ylabel(r"estimated $a_i$ [-]")
    ax.legend(ncol=min(n, 6), loc="best")
    return fig


def _finite_or_nan(values):
    values = np.array(values, dtype=float)
    values[~np.isfinite(values)] = np.nan
    return values


@_styled
def fig14(log):
    """Figure 14: dominant time constant of the 12th-order model linearised along the nominal
    trajectory (solid) and of the adaptive case's estimated ARMAX model (dashed). Non-finite values
    (no stable real dominant pole) are gaps. The y axis is logarithmic when the values are positive
    and span more than two decades."""
    tau_lin, tau_hat = _need(log, "linearization/time_constant", "cases/adaptive/time_constant")
    tau_lin, tau_hat = _finite_or_nan(tau_lin), _finite_or_nan(tau_hat)
    theta = log.data.get("cases/adaptive/theta")
    n = model_order(log, None if theta is None else np.atleast_2d(theta))
    word = ORDINALS.get(n, f"order-{n}") if n else "estimated"
    caption = FIGURES_BY_NUMBER[14].caption.replace("fourth-order", f"{word}-order")
    fig, ax = new_figure(caption)
    ax.plot(_samples(tau_lin.size), tau_lin, "-", label="linearised 12th-order model")
    ax.plot(_samples(tau_hat.size), tau_hat, "--", label=f"ARMAX model, n = {n}")
    ax.set_xlabel("sample")
    ax.set_ylabel("time constant [s]")
    both = np.concatenate([tau_lin, tau_hat])
    both = both[np.isfinite(both)]
    if both.size and both.min() > 0 and both.max() / both.min() > 100:
        ax.set_yscale("log")
    ax.legend(loc="best")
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
        The paper's caption (the figure's title).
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
     "Figure 14. Time constant histories: linearized 12th-order model (solid) versus the "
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
