"""Scalar performance measures of one closed-loop case, stored in the log's ``/metrics`` group."""

from __future__ import annotations

import numpy as np

#: metric name -> (description, units key); units "output" means the plant's output units
METRICS = {
    "rms_tracking_error": "RMS of the tracking error",
    "max_tracking_error": "maximum |tracking error|",
    "rms_correction": "RMS of the applied input correction Δu",
    "saturation_fraction": "fraction of samples with the input at a bound",
    "time_constant_agreement": "median |ln(tau_ARMAX / tau_lin)| after the burn-in (aircraft)",
}

#: the metrics :func:`case_metrics` computes (``time_constant_agreement`` comes from
#: :func:`time_constant_agreement`, for the aircraft)
CASE_METRICS = ("rms_tracking_error", "max_tracking_error", "rms_correction", "saturation_fraction")

#: fraction of the run left out of the time-constant agreement (the estimator's transient)
BURN_IN = 0.1


def time_constant_agreement(tau_armax, tau_lin, burn_in=BURN_IN):
    """Median over samples of |ln(τ_ARMAX / τ_lin)|, after the first ``burn_in`` of the run.

    The measure of how well the ARMAX model's dominant time constant follows the linearised
    12th-order model's (Fig. 14): 0 means identical, ln 2 = 0.69 a factor of two. Samples where
    either is not finite (a non-decaying or absent dominant mode) are left out; NaN when none is
    left.
    """
    a, b = np.asarray(tau_armax, dtype=float), np.asarray(tau_lin, dtype=float)
    start = int(burn_in * len(a))
    a, b = a[start:], b[start:]
    ok = np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
    return float(np.median(np.abs(np.log(a[ok] / b[ok])))) if ok.any() else float("nan")


def case_metrics(tracking_error, du, saturated=None):
    """RMS and maximum tracking error, RMS correction and saturation fraction of one case.

    Samples after a failure (NaN) are left out; a case with no finite sample gives NaN.
    """
    e = np.asarray(tracking_error, dtype=float)
    du = np.asarray(du, dtype=float)
    ok = np.isfinite(e)
    e, du_ok = e[ok], du[ok & np.isfinite(du)]
    sat = np.zeros(ok.sum()) if saturated is None else np.asarray(saturated, dtype=float)[ok]
    if e.size == 0:
        return dict.fromkeys(CASE_METRICS, float("nan"))
    return {
        "rms_tracking_error": float(np.sqrt(np.mean(e**2))),
        "max_tracking_error": float(np.max(np.abs(e))),
        "rms_correction": float(np.sqrt(np.mean(du_ok**2))) if du_ok.size else float("nan"),
        "saturation_fraction": float(np.mean(sat)),
    }
