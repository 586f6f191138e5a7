"""The registry of the paper's figures 3–17: each one's number, file name, caption, the run it
needs and the case it plots (:data:`FIGURES`), and :func:`select`, which picks that run from a set
of logs. The drawing functions are :mod:`.figures`' ``fig03`` … ``fig17``.

Spelling: the captions follow the paper's wording in msev's British spelling ("linearised"; the
paper prints "linearized"), like every other text of the report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import import_module

from .log_values import config_get, disturbance_kind, has_nominal, nominal_horizon

__all__ = ["FIGURES", "FIGURES_BY_NUMBER", "ROW_GROUPS", "FigureSpec", "select"]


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
    needs: str
    accepts: Callable
    case: str | None = None
    horizon: int | None = None

    @property
    def name(self) -> str:
        return f"fig{self.number:02d}_{self.slug}"

    @property
    def draw(self) -> Callable:
        """``draw(log, titles=False) -> Figure``: :mod:`.figures`' ``figNN`` (imported when first
        drawn, as matplotlib is)."""
        return getattr(import_module(".figures", __package__), f"fig{self.number:02d}")

    def missing(self, logs) -> str:
        """The line printed when no log of ``logs`` provides the figure."""
        line = f"fig{self.number:02d} needs {self.needs}"
        if self.horizon is None:
            return line
        # runs of this horizon that flew their cases without a nominal trajectory (their plant
        # computes none), as opposed to runs that failed before it
        plain = [log for log in logs if log.cases and not has_nominal(log)]
        kinds = sorted(
            {log.plant_kind or "?" for log in plain if log.config.get("horizon") == self.horizon}
        )
        if kinds:
            runs = ", ".join(f"plant={kind}" for kind in kinds)
            line += f" (an aircraft run: {runs} runs have no /nominal)"
        return line


def _nominal_figure(number, slug, caption, horizon, path):
    """The spec row of a figure of the nominal control for the horizon N = ``horizon``, drawn
    from ``path``: its ``needs`` and ``accepts`` follow from the horizon."""
    return (number, slug, caption, f"a run with horizon={horizon}",
            lambda log: path in log and nominal_horizon(log) == horizon, None, horizon)  # fmt: skip


def _calm(*paths):
    return lambda log: disturbance_kind(log) == "none" and all(p in log for p in paths)


def _turbulent(*paths):
    return lambda log: disturbance_kind(log) != "none" and all(p in log for p in paths)


_NOMINAL = "nominal/x", "nominal/z_desired"
_SPECS = [
    (3, "nominal_trajectory", "Figure 3. Nominal trajectory",
     "an aircraft run (a log with /nominal)", lambda log: all(p in log for p in _NOMINAL), None),
    _nominal_figure(4, "nominal_control_n2",
                    "Figure 4. Control signal for prediction horizon, N = 2", 2, "nominal/u"),
    _nominal_figure(5, "nominal_control_n20",
                    "Figure 5. Control signal for the prediction horizon, N = 20", 20,
                    "nominal/u"),
    _nominal_figure(6, "deflection_n2",
                    "Figure 6. Deflection from the nominal trajectory for the prediction horizon, "
                    "N = 2", 2, "nominal/deflection"),
    _nominal_figure(7, "deflection_n20",
                    "Figure 7. Deflection from the nominal trajectory for the prediction horizon, "
                    "N = 20", 20, "nominal/deflection"),
    _nominal_figure(8, "nominal_control_n4",
                    "Figure 8. Nominal control for the prediction horizon, N = 4", 4,
                    "nominal/u"),
    (9, "tracking_error_adaptive",
     "Figure 9. Errors in tracking the nominal state trajectory for the adaptive controller",
     "a run with disturbance=none and the adaptive case",
     _calm("cases/adaptive/tracking_error"), "adaptive"),
    (10, "tracking_error_fixed",
     "Figure 10. Errors in tracking the nominal state trajectory for the fixed controller",
     "a run with disturbance=none and the fixed case",
     _calm("cases/fixed/tracking_error"), "fixed"),
    (11, "correction_adaptive",
     "Figure 11. Correction of the input sequence for the adaptive controller",
     "a run with disturbance=none and the adaptive case", _calm("cases/adaptive/du"),
     "adaptive"),
    (12, "correction_fixed",
     "Figure 12. Correction of the input sequence for the fixed controller",
     "a run with disturbance=none and the fixed case", _calm("cases/fixed/du"), "fixed"),
    (13, "estimated_a", "Figure 13. Estimated parameters of the polynomial A",
     "a run with disturbance=none and the adaptive case", _calm("cases/adaptive/theta"),
     "adaptive"),
    (14, "time_constants",
     "Figure 14. Time constant histories: linearised 12th-order model (solid) versus the "
     "fourth-order ARMAX model (dashed)",
     "an aircraft run with disturbance=none and the adaptive case (with /linearization)",
     _calm("linearization/time_constant", "cases/adaptive/time_constant"), "adaptive"),
    (15, "turbulence_v", "Figure 15. Air turbulence velocity versus sample",
     "a run with turbulence (disturbance=paper)", _turbulent("disturbance/gust"), None),
    (16, "tracking_error_turbulence",
     "Figure 16. Errors in tracking the nominal state trajectory in the presence of "
     "air-turbulence signals",
     "a run with turbulence (disturbance=paper) and the adaptive case",
     _turbulent("cases/adaptive/tracking_error"), "adaptive"),
    (17, "correction_turbulence",
     "Figure 17. Correction of the input sequence in the presence of air-turbulence signals",
     "a run with turbulence (disturbance=paper) and the adaptive case",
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
        not has_nominal(log),
        nominal_horizon(log) != 4,
        order != 4,
        disturbance_kind(log) not in ("none", "paper"),
        seed if isinstance(seed, int) else 1 << 62,
        str(log.path),
    )


def select(spec, logs):
    """The log that figure ``spec`` is drawn from (see :func:`_rank`), or None."""
    candidates = [log for log in logs if spec.accepts(log)]
    return min(candidates, key=_rank) if candidates else None
