"""Scalar performance measures of one closed-loop case, stored in the log's ``/metrics`` group.

The evaluation cost of every case, stated once (issue 21 §2, docs/config.md ``evaluation``):

    J = E{e²} + ρ_u·E{Δu²} + ρ_r·E{(Δu(k) − Δu(k−1))²}

with e the tracking error (the plant's output units), Δu the correction (input units), the
expectations the means over the samples run, and ρ_u, ρ_r in output²/input². J is thus
``rms_tracking_error² + ρ_u·rms_correction² + ρ_r·rms_correction_rate²`` of the same case, in
output² (m² on the aircraft).
"""

from __future__ import annotations

import numpy as np

#: metric name -> description (units: see docs/log-format.md)
METRICS = {
    "rms_tracking_error": "RMS of the tracking error e",
    "max_tracking_error": "maximum |tracking error|",
    "rms_correction": "RMS of the applied input correction Δu",
    "saturation_fraction": "fraction of samples with the input at a bound",
    "rms_correction_rate": "RMS of Δu(k) − Δu(k−1), k ≥ 1 (input units per sample)",
    "du_limited_fraction": "fraction of the steps run whose Δu was limited (events_du_clips)",
    "tracking_bias": "mean of e after the first evaluation.transient samples",
    "evaluation_cost": "J = E{e²} + ρ_u·E{Δu²} + ρ_r·E{(Δu(k) − Δu(k−1))²} (output²)",
    "time_constant_agreement": "median |ln(tau_ARMAX / tau_lin)| after the burn-in (aircraft)",
    "unstable_fraction": "fraction of the steps run whose frozen-time closed loop has radius >= 1",
    "nmp_fraction": "fraction of the steps run whose estimated B has a zero outside |z| = 1",
    "parameter_error": "mean ||theta_hat - theta_true|| / ||theta_true|| after the transient",
    "model_error": "mean ||h_hat - h_true|| / ||h_true|| (first M Markov parameters) after it",
}

#: the metrics :func:`case_metrics` computes (``time_constant_agreement`` comes from
#: :func:`time_constant_agreement`, for the aircraft)
CASE_METRICS = (
    "rms_tracking_error", "max_tracking_error", "rms_correction", "saturation_fraction",
    "rms_correction_rate", "du_limited_fraction", "tracking_bias", "evaluation_cost",
)  # fmt: skip

#: the health of the adaptive loop (:func:`health_metrics`), for the cases that log its datasets
HEALTH_METRICS = ("unstable_fraction", "nmp_fraction", "parameter_error", "model_error")

#: The per-step errors against the truth (:func:`health_series`) that a case logs where the
#: truth is known, and whose means after the transient are the metrics of the same names.
HEALTH_SERIES = ("parameter_error", "model_error")

#: The weights of J and the transient of the bias when a configuration has no ``evaluation``
#: section (a log written before it existed); conf/config.yaml holds the same values
#: (tests/test_metrics_cost.py checks it), and docs/config.md says why these:
#:
#: - ``rho_u`` = 1e5 m²/rad² on the Aerosonde: 3.2 mrad of RMS correction costs as much as 1 m
#:   of RMS tracking error, so that for the tuned laws of ``make compare`` (RMS e ≈ 4.2 m, RMS Δu
#:   ≈ 0.011 rad) the effort term (≈ 12 m²) is of the order of E{e²} (≈ 17 m²): neither decides
#:   alone. It is the weight of issue 21's example.
#: - ``rho_r`` = ``rho_u``: a change of Δu from one step to the next costs as much as Δu itself.
#:   A smooth correction (its step-to-step change much smaller than itself) pays little for it; a
#:   white one pays 2·ρ_u·E{Δu²} more, a relay switching sign on the noise up to 4·ρ_u·E{Δu²}.
#: - ``transient`` = 200 samples (100 s at T = 0.5 s, a sixth of the paper's run): the samples
#:   left out of the bias, over which the 5 m initial offset and the estimator's start decay.
EVALUATION = {"rho_u": 1.0e5, "rho_r": 1.0e5, "transient": 200}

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


def correction_rate(du):
    """Δu(k) − Δu(k−1) for k = 1 … K−1, where both samples are finite: K − 1 values for a
    complete case (the first sample has no predecessor in the log and is no change)."""
    du = np.asarray(du, dtype=float)
    rate = np.diff(du)
    return rate[np.isfinite(rate)]


def mean_after_transient(values, transient=EVALUATION["transient"]):
    """The mean of a per-step series after its first ``transient`` samples, over the finite
    ones; NaN when none is left (a run no longer than the transient, or a case that failed
    within it)."""
    v = np.asarray(values, dtype=float)[int(transient) :]
    v = v[np.isfinite(v)]
    return float(np.mean(v)) if v.size else float("nan")


def tracking_bias(tracking_error, transient=EVALUATION["transient"]):
    """The mean of the tracking error after its first ``transient`` samples
    (:func:`mean_after_transient`)."""
    return mean_after_transient(tracking_error, transient)


def evaluation_cost(mean_square_error, mean_square_correction, mean_square_rate, rho_u, rho_r):
    """J = E{e²} + ρ_u·E{Δu²} + ρ_r·E{(Δu(k) − Δu(k−1))²} from the three mean squares.

    A term whose weight is 0 is left out, so that a case without a rate (one sample) still has
    J when ρ_r = 0; NaN when a weighted term is NaN.
    """
    cost = float(mean_square_error)
    for weight, value in ((rho_u, mean_square_correction), (rho_r, mean_square_rate)):
        if weight:
            cost += float(weight) * float(value)
    return cost


def _rms(values):
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def case_metrics(tracking_error, du, saturated=None, du_clips=None, evaluation=None):
    """The metrics of one case (:data:`CASE_METRICS`).

    Parameters
    ----------
    tracking_error, du : array_like, shape (K,)
        The case's tracking error e and correction Δu; samples after a failure are NaN and left
        out.
    saturated : array_like of bool, optional
        Where the input was at a bound (the saturation fraction is 0 without it).
    du_clips : int, optional
        How many steps Δu was limited (the case's ``events_du_clips``); the limited fraction is
        it over the steps run (the finite samples of e), NaN without it.
    evaluation : dict, optional
        ``rho_u``, ``rho_r`` and ``transient`` (the configuration's ``evaluation``); missing keys
        take :data:`EVALUATION`.

    Returns
    -------
    dict
        Every name of :data:`CASE_METRICS`; NaN everywhere for a case with no finite sample.
    """
    weights = {**EVALUATION, **(evaluation or {})}
    e_all = np.asarray(tracking_error, dtype=float)
    du = np.asarray(du, dtype=float)
    ok = np.isfinite(e_all)
    e, du_ok = e_all[ok], du[ok & np.isfinite(du)]
    sat = np.zeros(ok.sum()) if saturated is None else np.asarray(saturated, dtype=float)[ok]
    if e.size == 0:
        return dict.fromkeys(CASE_METRICS, float("nan"))
    rate = correction_rate(np.where(ok, du, np.nan))
    rms_e, rms_du, rms_rate = _rms(e), _rms(du_ok), _rms(rate)
    limited = float("nan") if du_clips is None else float(du_clips) / e.size
    cost = evaluation_cost(rms_e**2, rms_du**2, rms_rate**2, weights["rho_u"], weights["rho_r"])
    return {
        "rms_tracking_error": rms_e,
        "max_tracking_error": float(np.max(np.abs(e))),
        "rms_correction": rms_du,
        "saturation_fraction": float(np.mean(sat)),
        "rms_correction_rate": rms_rate,
        "du_limited_fraction": limited,
        "tracking_bias": tracking_bias(e_all, weights["transient"]),
        "evaluation_cost": cost,
    }


def _fraction_at_least(values, limit, strict=False):
    """The share of the finite ``values`` that are ≥ ``limit`` (> with ``strict``); NaN when
    none is finite."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return float("nan")
    return float(np.mean(values > limit if strict else values >= limit))


def parameter_errors(theta, theta_true):
    """‖Θ̂(k) − Θ(k)‖ / ‖Θ(k)‖ at every step (Euclidean norms over [a, b, d]).

    Parameters
    ----------
    theta : array_like, shape (K, 3n)
        Θ̂(k).
    theta_true : array_like, shape (3n,) or (K, 3n)
        The truth: one Θ for every step, or the one in force at each step.

    Returns
    -------
    ndarray, shape (K,)
        NaN where Θ̂(k) is not finite or ‖Θ(k)‖ = 0.
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    true = np.asarray(theta_true, dtype=float)
    scale = np.broadcast_to(np.linalg.norm(true, axis=-1), theta.shape[:1])
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.linalg.norm(theta - true, axis=-1) / scale
    return np.where(scale > 0.0, out, np.nan)


def theta_in_order(truth, order):
    """The truth's rows [a, b, d] of its own order m in the model's order n: each polynomial
    zero-padded to n; None when m > n (no Θ of the model is the plant) or the truth is None.

    Parameters
    ----------
    truth : array_like, shape (K, 3m), or None
    order : int
        n.
    """
    if truth is None:
        return None
    truth = np.asarray(truth, dtype=float)
    m = truth.shape[-1] // 3
    if m > order:
        return None
    out = np.zeros((*truth.shape[:-1], 3, int(order)))
    out[..., :m] = truth.reshape(*truth.shape[:-1], 3, m)
    return out.reshape(*truth.shape[:-1], 3 * int(order))


def health_series(theta, theta_true=None, markov_true=None):
    """The per-step errors of a case's estimate against the truth, where it is known
    (:data:`HEALTH_SERIES`).

    Parameters
    ----------
    theta : array_like, shape (K, 3n)
        Θ̂(k).
    theta_true : array_like, shape (K, 3n) or (3n,), optional
        The true Θ in the model's order in force at each step (:func:`theta_in_order`); None:
        not known, no ``parameter_error``.
    markov_true : array_like, shape (K, M), optional
        The truth's first M Markov parameters at each step
        (:meth:`~msev_cli.plant.loop.LoopPlant.true_markov`); None: no ``model_error``.

    Returns
    -------
    dict
        ``parameter_error`` (:func:`parameter_errors`) and ``model_error``
        (:func:`msev_cli.model_error.model_errors`), each (K,), where its truth is given.
    """
    from .model_error import model_errors

    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    out = {}
    if theta_true is not None:
        out["parameter_error"] = parameter_errors(theta, theta_true)
    if markov_true is not None:
        out["model_error"] = model_errors(theta, theta.shape[1] // 3, markov_true)
    return out


def health_metrics(radius=None, b_zeros=None, errors=None, transient=EVALUATION["transient"]):
    """The health of the adaptive loop over one case (:data:`HEALTH_METRICS`), from its series.

    Parameters
    ----------
    radius : array_like, shape (K,), optional
        The frozen-time closed loop's spectral radius (``closed_loop_radius``); None: the case
        has none, and ``unstable_fraction`` is left out.
    b_zeros : array_like, shape (K,), optional
        The largest |zero| of B̂ (``b_zero_radius``); None: ``nmp_fraction`` is left out.
    errors : dict, optional
        The case's per-step errors against the truth (:func:`health_series`); None: the case
        has no Θ̂ (a model-free law), and the errors are left out.
    transient : int
        The samples left out of the errors' means (``evaluation.transient``).

    Returns
    -------
    dict
        ``unstable_fraction``: the share of the steps run with radius ≥ 1; ``nmp_fraction``: with
        a zero of B̂ strictly outside the unit circle; ``parameter_error`` and ``model_error``:
        the mean of each per-step error over the finite steps after ``transient``
        (:func:`mean_after_transient`), NaN where the truth is not known.
    """
    out = {}
    if radius is not None:
        out["unstable_fraction"] = _fraction_at_least(radius, 1.0)
    if b_zeros is not None:
        out["nmp_fraction"] = _fraction_at_least(b_zeros, 1.0, strict=True)
    if errors is not None:
        for name in HEALTH_SERIES:
            series = errors.get(name)
            out[name] = float("nan") if series is None else mean_after_transient(series, transient)
    return out


#: The recovery measures after a scenario's events (:func:`recovery_time`, docs/log-format.md):
#: ``window`` [s], the length of the moving RMS of e that must stay in the band (20 s: 40
#: samples at T = 0.5 s, about seven of the Aerosonde's dominant 2.8 s time constant and two
#: phugoid periods, long enough that the RMS of a steady flight varies by much less than the
#: band's factor); ``band``, the band's factor on the RMS of e before the first event (2: a
#: steady flight's moving RMS stays within it, a loss of tracking leaves it).
RECOVERY = {"window": 20.0, "band": 2.0}

#: The case attributes of the recovery measures (:func:`event_measures`).
EVENT_MEASURES = ("recovery_time", "peak_error_after_event")


def moving_rms(values, width):
    """The RMS of the last ``width`` samples at each sample k (of the k + 1 samples there are
    before ``width``): sqrt(mean of e(j)² over max(0, k − width + 1) ≤ j ≤ k). NaN from the first
    non-finite sample on."""
    e = np.asarray(values, dtype=float)
    width = max(1, int(width))
    squares = np.cumsum(np.concatenate(([0.0], e * e)))
    k = np.arange(e.size)
    start = np.maximum(0, k - width + 1)
    return np.sqrt((squares[k + 1] - squares[start]) / (k + 1 - start))


def recovery_band(tracking_error, first_event, T, transient=EVALUATION["transient"],
                  window=RECOVERY["window"], band=RECOVERY["band"]):  # fmt: skip
    """The band that :func:`recovery_time` measures against: ``band`` × the RMS of e before the
    first event's sample, over the samples after the ``transient`` when there are at least a
    ``window`` of them, else over every sample before the event (finite ones only; NaN when
    there are none)."""
    e = np.asarray(tracking_error, dtype=float)[: int(first_event)]
    if e.size - int(transient) >= max(1, round(window / T)):
        e = e[int(transient) :]
    e = e[np.isfinite(e)]
    return float(band) * _rms(e)


def recovery_time(tracking_error, event_samples, T, transient=EVALUATION["transient"],
                  window=RECOVERY["window"], band=RECOVERY["band"]):  # fmt: skip
    """The time after the last event until the tracking error stays within the band.

    The moving RMS of e over ``window`` seconds (:func:`moving_rms`) must stay within
    :func:`recovery_band` (``band`` × the RMS of e before the first event) from the sample k* on,
    to the end of the run; the recovery time is (k* − k_last)·T, with k_last the sample from
    which the last event acts (0: it never left the band).

    Parameters
    ----------
    tracking_error : array_like, shape (K,)
        The case's e (NaN after a failure).
    event_samples : sequence of int
        The samples from which the events act (:func:`msev_cli.plant.scenario.event_sample`).
    T : float
        The sampling period [s].
    transient, window, band
        See :func:`recovery_band`.

    Returns
    -------
    float
        Seconds; NaN without an event; inf when e does not stay within the band until the end
        of the run (its moving RMS is outside at the last sample) or the case failed after the
        last event began (a non-finite e from k_last on).
    """
    if len(event_samples) == 0:
        return float("nan")
    e = np.asarray(tracking_error, dtype=float)
    first, last = int(min(event_samples)), int(max(event_samples))
    if last >= e.size or not np.all(np.isfinite(e[last:])):
        return float("inf")
    limit = recovery_band(e, first, T, transient, window, band)
    rms = moving_rms(e, round(window / T))[last:]
    outside = ~(rms <= limit)
    if outside[-1]:
        return float("inf")
    if not outside.any():
        return 0.0
    return float((np.flatnonzero(outside)[-1] + 1) * T)


def peak_error_after_event(tracking_error, event_samples):
    """max |e| from the first event's sample on (finite samples); NaN without an event or
    without a finite sample after it."""
    if len(event_samples) == 0:
        return float("nan")
    e = np.asarray(tracking_error, dtype=float)[int(min(event_samples)) :]
    e = e[np.isfinite(e)]
    return float(np.max(np.abs(e))) if e.size else float("nan")


def event_measures(tracking_error, event_samples, T, transient=EVALUATION["transient"]):
    """The case's :data:`EVENT_MEASURES`: ``recovery_time`` and ``peak_error_after_event``
    (both NaN without an event)."""
    return {"recovery_time": recovery_time(tracking_error, event_samples, T, transient),
            "peak_error_after_event": peak_error_after_event(tracking_error, event_samples)}  # fmt: skip
