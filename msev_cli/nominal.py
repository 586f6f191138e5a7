"""The nominal control of eq. (31) and Fig. 2: a receding-horizon search over a held elevator.

At each sample k, starting from the current nominal state, the elevator δE is held constant over the N
samples k … k+N−1 and chosen to minimise the squared deflection of Z at (k+N)T from the trajectory::

    δE_nom(kT) = argmin_{lo ≤ δE ≤ hi} [Z((k+N)T) − Z_nom((k+N)T)]²,   δA = δR = 0.

Only the first sample is applied: the nominal state advances by one period with that δE (through the
aircraft's thrust rule and lateral inner loop, with the plant's own substeps), and the search starts
again at k+1 from there, warm-started from the solution at k.

Prediction
    The hot loop, "integrate N samples from x with δE held, return the squared deflection", is the
    compiled :func:`deflection_cost`, which calls the plant's compiled ``integrate.step`` with
    ``n_sub`` RK4 substeps per period (``nominal.n_sub``, default 20, h = 25 ms at T = 0.5 s;
    ``null`` uses the plant's own). A candidate whose prediction leaves the plant's domain (stall,
    minimum airspeed, NaN) costs :data:`PENALTY`.
Search
    ``method="bounded"`` (default): Brent's bounded minimisation, SciPy's
    ``minimize_scalar(method="bounded")`` (:func:`fminbound`) on the compiled cost, over a window
    of half-width ``window`` around the previous sample's solution; if the optimum lands on an
    edge of the window that is not a bound, again over the full bounds. ``method="secant"``:
    :func:`secant_search`, a compiled bounded secant iteration on the signed deflection from the
    previous solution and slope, with ``bounded`` as its fallback. ``method="nelder-mead"`` (the
    paper's choice): :func:`scipy.optimize.minimize` with ``method="Nelder-Mead"`` and bounds, from
    the previous solution with an initial simplex of width ``simplex_step``. Every method ends
    with the same check: a solution within ``snap`` of a bound is compared with the bound itself
    and replaced by it if no worse, so that "on a bound" is exact.
Infeasibility
    Runs of at least ``infeasible_run`` consecutive samples whose optimum sits on a bound or is
    limited by the plant's domain become warnings (``status="infeasible"``), or an error with
    ``on_infeasible="error"``; a nominal state that leaves the domain stops the computation
    (``status="failed"``).
Cache
    :func:`load_or_compute_nominal` stores results under ``cache_dir`` as ``nominal-<key>.npz``, keyed by
    :func:`cache_key`, and writes them atomically (temporary file in the same directory, then
    :func:`os.replace`), so parallel jobs computing the same key are safe.

SciPy's optimisers are imported inside the functions that use them, so that :func:`validate`,
which runs before every job of a sweep, does not load them.

See ``docs/nominal.md`` for the tolerances and measured behaviour.
"""

from __future__ import annotations

import hashlib
import json
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from . import trajectory as _trajectory
from .cache import atomic_savez, code_fingerprint, content_key, drop_stale_kernels, load_npz
from .config import NOMINAL_DEFAULTS as DEFAULTS
from .config import NOMINAL_METHODS as METHODS
from .config import as_finite, as_int, validate_horizon
from .config import validate_nominal as validate
from .errors import ConfigError, SimulationFailure
from .plant import integrate as _integrate
from .plant import state as _st

__all__ = [
    "CACHE_FORMAT",
    "DEFAULTS",
    "METHODS",
    "NominalResult",
    "bounded_search",
    "cache_key",
    "cache_path",
    "check_feasibility",
    "compute_nominal",
    "deflection_cost",
    "deflection",
    "fminbound",
    "infeasible_runs",
    "load_or_compute_nominal",
    "predict",
    "secant_search",
    "validate",
    "validate_horizon",
]

#: Version of the cache file layout and of the algorithm; bump it to invalidate every cached nominal.
CACHE_FORMAT = 1

#: Cost of a candidate whose prediction leaves the plant's domain (m²).
PENALTY = 1.0e12

#: Keys of the nominal section that change the computed arrays (and so enter the cache key).
OPTIMISER_KEYS = (
    "method",
    "bounds",
    "xatol",
    "fatol",
    "maxiter",
    "window",
    "simplex_step",
    "snap",
    "n_sub",
)


def _validate_run(T, samples, horizon):
    T = as_finite("T", T, "must be a finite number > 0 (s)")
    if T <= 0.0:
        raise ConfigError("T", T, "must be a finite number > 0 (s)")
    return T, as_int("samples", samples, 1), validate_horizon(horizon)


# --------------------------------------------------------------------------------------------------
# the compiled prediction and search


@numba.njit(cache=True)
def predict(x0, de, horizon, T, n_sub, t0, params):
    """Integrate ``horizon`` samples from ``x0`` with δE = ``de`` held and δA = δR = 0 (compiled).

    Returns the state at ``t0 + horizon*T``, or NaNs if a step leaves the plant's domain.
    """
    u = np.zeros(3)
    u[_st.DE] = de
    wind = np.zeros(3)
    x = x0.copy()
    for j in range(horizon):
        x = _integrate.step(x, u, T, n_sub, t0 + j * T, wind, params)
        if _integrate.domain_error(x, params) != 0:
            x[:] = np.nan
            return x
    return x


@numba.njit(cache=True)
def deflection_cost(de, x0, horizon, T, n_sub, t0, params, table, mode):
    """Eq. (31): the cost [Z((k+N)T) − Z_nom((k+N)T)]² of holding δE = ``de`` from ``x0`` (compiled).

    Parameters
    ----------
    de : float
        Candidate elevator deflection (rad), held over ``horizon`` samples.
    x0 : ndarray, shape (12,)
        Nominal state at ``t0`` = kT.
    horizon : int
        N.
    T : float
        Sampling period (s).
    n_sub : int
        RK4 substeps per period of the prediction.
    t0 : float
        kT (s).
    params : ndarray
        The aircraft's parameter vector.
    table, mode
        The trajectory, from :meth:`msev_cli.trajectory.Trajectory.table` and ``.mode``.

    Returns
    -------
    float
        The squared deflection (m²), or :data:`PENALTY` if the prediction leaves the domain.
    """
    e = deflection(de, x0, horizon, T, n_sub, t0, params, table, mode)
    if not np.isfinite(e):
        return PENALTY
    return e * e


@numba.njit(cache=True)
def deflection(de, x0, horizon, T, n_sub, t0, params, table, mode):
    """The signed deflection Z((k+N)T) − Z_nom((k+N)T) (m) of holding δE = ``de`` (compiled).

    Arguments as :func:`deflection_cost`; NaN if the prediction leaves the plant's domain.
    """
    x = predict(x0, de, horizon, T, n_sub, t0, params)
    z = x[_st.Z]
    if not np.isfinite(z):
        return np.nan
    return z - _trajectory.z_nom_eval(table, mode, x[_st.X], t0 + horizon * T)


def fminbound(a, b, xatol, maxfun, x0, horizon, T, n_sub, t0, params, table, mode):
    """Brent's bounded minimisation of :func:`deflection_cost` over δE in [a, b].

    :func:`scipy.optimize.minimize_scalar` with ``method="bounded"`` (``xatol``, ``maxiter =
    maxfun``) on the compiled cost, counting the evaluations that left the plant's domain.

    Returns
    -------
    xf, fx : float
        The minimiser and its cost.
    nfev : int
        Cost evaluations.
    npen : int
        Evaluations whose prediction left the plant's domain (cost :data:`PENALTY`).
    """
    from scipy.optimize import minimize_scalar

    penalised = [0]

    def cost(de):
        f = deflection_cost(de, x0, horizon, T, n_sub, t0, params, table, mode)
        penalised[0] += f >= PENALTY
        return f

    res = minimize_scalar(
        cost, bounds=(a, b), method="bounded", options={"xatol": xatol, "maxiter": maxfun}
    )
    return float(res.x), float(res.fun), int(res.nfev), penalised[0]


@numba.njit(cache=True)
def _snap(de, f, lo, hi, snap, x0, horizon, T, n_sub, t0, params, table, mode):
    """Replace a solution within ``snap`` of a bound by the bound when that is no worse."""
    n = 0
    for bound in (lo, hi):
        if abs(de - bound) <= snap and de != bound:
            fb = deflection_cost(bound, x0, horizon, T, n_sub, t0, params, table, mode)
            n += 1
            if fb <= f:
                de = bound
                f = fb
    return de, f, n


def bounded_search(
    guess, lo, hi, window, xatol, maxfun, snap, x0, horizon, T, n_sub, t0, params, table, mode
):
    """Eq. (31) at one sample by the warm-started bounded method.

    :func:`fminbound` over ``[guess − window, guess + window] ∩ [lo, hi]``; if the minimiser is
    within ``10 xatol`` of an edge of that window that is not a bound, again over ``[lo, hi]``
    (the better of the two is kept); then :func:`_snap`.

    Returns
    -------
    de, f : float
        The elevator (rad) and its cost (m²).
    nfev : int
        Cost evaluations.
    npen : int
        Evaluations whose prediction left the plant's domain.
    """
    a = max(lo, guess - window)
    b = min(hi, guess + window)
    de, f, n, npen = fminbound(a, b, xatol, maxfun, x0, horizon, T, n_sub, t0, params, table, mode)
    edge = 10.0 * xatol
    if (a > lo and de - a <= edge) or (b < hi and b - de <= edge):
        de2, f2, n2, p2 = fminbound(
            lo, hi, xatol, maxfun, x0, horizon, T, n_sub, t0, params, table, mode
        )
        n += n2
        npen += p2
        if f2 <= f:
            de = de2
            f = f2
    de, f, n3 = _snap(de, f, lo, hi, snap, x0, horizon, T, n_sub, t0, params, table, mode)
    return de, f, n + n3, npen


@numba.njit(cache=True)
def secant_search(
    guess, slope, lo, hi, xatol, maxfun, snap, x0, horizon, T, n_sub, t0, params, table, mode
):  # fmt: skip
    """Eq. (31) at one sample by a bounded secant iteration on the signed deflection (compiled).

    Where the deflection e(δE) = Z((k+N)T) − Z_nom((k+N)T) is monotone in δE, the minimiser of e²
    over [lo, hi] is the root of e, or the bound nearest to it. From ``guess`` the iteration takes
    secant steps clipped to the bounds, the first with ``slope`` (de/dδE at the previous sample),
    and stops when a step is at most ``xatol`` or when it is clipped onto the bound it starts
    from. It gives up (``converged`` false; the caller falls back to :func:`bounded_search`) when
    the slope is not usable, changes sign (e is not monotone there), a prediction leaves the
    domain, or ``maxfun`` is reached.

    Returns
    -------
    de, f : float
        The elevator (rad) and its cost e² (m²).
    nfev : int
        Evaluations. None left the domain: the iteration gives up at the first that does.
    slope : float
        The last secant slope (m/rad), the next sample's first slope.
    converged : bool
        False when the iteration gave up; ``de``, ``f`` are then not a solution.
    """
    a = guess
    ea = deflection(a, x0, horizon, T, n_sub, t0, params, table, mode)
    n = 1
    ok = np.isfinite(ea)
    s = slope
    if ok and not (np.isfinite(s) and s != 0.0):
        h = 1e-3 if a + 1e-3 <= hi else -1e-3
        eh = deflection(a + h, x0, horizon, T, n_sub, t0, params, table, mode)
        n += 1
        s = (eh - ea) / h
        ok = np.isfinite(s) and s != 0.0
    best, ebest = a, ea
    converged = False
    while ok and n < maxfun:
        b = a - ea / s
        b = min(max(b, lo), hi)
        if b == a:  # clipped onto the bound it starts from: the root lies beyond it
            converged = True
            break
        eb = deflection(b, x0, horizon, T, n_sub, t0, params, table, mode)
        n += 1
        if not np.isfinite(eb):
            ok = False
            break
        if abs(eb) <= abs(ebest):
            best, ebest = b, eb
        if abs(b - a) <= xatol:
            converged = True
            break
        s_new = (eb - ea) / (b - a)
        if not np.isfinite(s_new) or s_new == 0.0 or s_new * s < 0.0:
            ok = False
            break
        s = s_new
        a, ea = b, eb
    if not converged:
        return best, ebest * ebest, n, np.nan, False
    de, f, n3 = _snap(best, ebest * ebest, lo, hi, snap, x0, horizon, T, n_sub, t0, params, table,
                      mode)  # fmt: skip
    return de, f, n + n3, s, True


# --------------------------------------------------------------------------------------------------
# results


@dataclass
class NominalResult:
    """The nominal trajectory and control of eq. (31).

    Attributes
    ----------
    x : ndarray, shape (K+1, 12)
        Nominal states x(kT), k = 0 … K (NaN after a failure).
    u : ndarray, shape (K, 3)
        Nominal inputs [δA, δE, δR] (rad) held over [kT, (k+1)T); δA = δR = 0.
    z_desired : ndarray, shape (K+1,)
        Z_nom at each nominal state (m, down): at its X (``along: x``) or at kT (``along: time``).
    deflection : ndarray, shape (K+1,)
        Z − Z_nom (m).
    evaluations : ndarray, shape (K,)
        Cost evaluations (each an N-sample prediction) spent on each sample's search.
    horizon : int
        N.
    method : str
        ``"bounded"`` or ``"nelder-mead"``.
    bounds : tuple of float
        Elevator bounds (rad).
    T : float
        Sampling period (s).
    status : str
        ``"ok"``; ``"infeasible"``: for ``infeasible_run`` consecutive samples or more the optimum sat
        on an elevator bound, or was limited by the plant's domain (candidates that stall or slow
        below the minimum airspeed within the horizon); ``"failed"``: the nominal state itself left
        the plant's domain and the computation stopped.
    warnings : list of str
        Human-readable warnings, for the log.
    failure : str or None
        Why the computation stopped, when ``status == "failed"``.
    failure_step : int or None
        The sample k whose step left the domain.
    domain_limited : ndarray of bool, shape (K,)
        Some candidate of this sample's search left the plant's domain within the horizon.
    """

    x: np.ndarray
    u: np.ndarray
    z_desired: np.ndarray
    deflection: np.ndarray
    evaluations: np.ndarray
    horizon: int
    method: str
    bounds: tuple
    T: float
    status: str = "ok"
    warnings: list = field(default_factory=list)
    failure: str | None = None
    failure_step: int | None = None
    domain_limited: np.ndarray | None = None

    def __post_init__(self):
        if self.domain_limited is None:
            self.domain_limited = np.zeros(len(self.u), dtype=bool)

    @property
    def delta_e(self):
        """Nominal elevator δE(kT) (rad), shape (K,)."""
        return self.u[:, _st.DE]

    def at_bound(self):
        """Boolean (K,): δE sits exactly on a bound."""
        de = self.delta_e
        return (de <= self.bounds[0]) | (de >= self.bounds[1])

    def summary(self):
        """The §5 measures: RMS and max |deflection| (m), total variation of δE (rad), fraction of
        samples on a bound, mean evaluations per sample."""
        ok = np.isfinite(self.deflection)
        de = self.delta_e[np.isfinite(self.delta_e)]
        return {
            "rms_deflection": float(np.sqrt(np.mean(self.deflection[ok] ** 2))),
            "max_deflection": float(np.max(np.abs(self.deflection[ok]))),
            "total_variation": float(np.sum(np.abs(np.diff(de)))),
            "fraction_at_bound": float(np.mean(self.at_bound())),
            "evaluations_per_sample": float(np.mean(self.evaluations)),
        }

    def attrs(self):
        """Scalar attributes for the log's ``/nominal`` group (``cache_hit`` is the caller's)."""
        return {
            "horizon": int(self.horizon),
            "method": self.method,
            "bounds": [float(b) for b in self.bounds],
            "T": float(self.T),
            "status": self.status,
            "warnings": list(self.warnings),
            "failure": self.failure or "",
            "failure_step": -1 if self.failure_step is None else int(self.failure_step),
        }


def _runs(mask):
    """(start, stop) index pairs of the runs of True in a boolean array."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def infeasible_runs(result, infeasible_run):
    """The runs of at least ``infeasible_run`` consecutive constrained samples.

    Returns
    -------
    list of (int, str)
        ``(first sample k, message)`` for every run on the lower bound, on the upper bound, or
        limited by the plant's domain, in order of ``k``.
    """
    de = result.delta_e
    lo, hi = result.bounds
    T, run = result.T, infeasible_run
    found = []
    kinds = (
        (de <= lo, f"sits on the lower elevator bound {lo:+.3f} rad"),
        (de >= hi, f"sits on the upper elevator bound {hi:+.3f} rad"),
        (result.domain_limited, "is limited by the aircraft's domain (stall or minimum airspeed)"),
    )
    for mask, what in kinds:
        for start, stop in _runs(mask):
            if stop - start >= run:
                found.append(
                    (
                        start,
                        f"infeasible trajectory: the optimum of eq. (31) {what} for "
                        f"{stop - start} consecutive samples (k = {start}…{stop - 1}, "
                        f"t = {start * T:.1f}–{(stop - 1) * T:.1f} s; infeasible_run = {run})",
                    )
                )
    return sorted(found)


def check_feasibility(result, infeasible_run, on_infeasible="warn"):
    """Apply the infeasibility rule to a result (computed or loaded from the cache).

    Adds a warning for every run of :func:`infeasible_runs` and sets ``status = "infeasible"``
    (unless already ``"failed"``). With ``on_infeasible="error"`` an infeasible or failed result
    raises :class:`~msev_cli.errors.SimulationFailure` instead. Otherwise every warning is also
    issued with :func:`warnings.warn` (``RuntimeWarning``), so that it is never silent.
    """
    found = infeasible_runs(result, infeasible_run)
    for _, msg in found:
        if msg not in result.warnings:
            result.warnings.append(msg)
    if found and result.status == "ok":
        result.status = "infeasible"
    if on_infeasible == "error":
        if result.status == "failed":
            raise SimulationFailure(result.failure_step, f"nominal control: {result.failure}")
        if found:
            raise SimulationFailure(found[0][0], f"nominal control: {found[0][1]}")
    for msg in result.warnings:
        warnings.warn(f"nominal control: {msg}", RuntimeWarning, stacklevel=3)
    return result


# --------------------------------------------------------------------------------------------------
# the search


def _progress_bar(total, enabled, desc):
    from tqdm.auto import tqdm

    stream = sys.stderr
    on = bool(enabled) and hasattr(stream, "isatty") and stream.isatty()
    return tqdm(total=total, desc=desc, unit="sample", disable=not on, leave=False, file=stream)


def _nelder_mead(cfg, x0, t0, guess, horizon, T, n_pred, params, table, mode):
    """Eq. (31) at one sample by Nelder–Mead (SciPy, with bounds), from ``guess``.

    The initial simplex is ``[guess, guess ± simplex_step]``; the search stops when the simplex is
    within ``xatol`` in δE and ``fatol`` in cost. Returns ``(de, f, nfev, npen)``.
    """
    from scipy.optimize import minimize

    lo, hi = cfg["bounds"]
    count = [0, 0]

    def cost(v):
        count[0] += 1
        f = deflection_cost(float(v[0]), x0, horizon, T, n_pred, t0, params, table, mode)
        count[1] += f >= PENALTY
        return f

    step = cfg["simplex_step"]
    other = guess + step if guess + step <= hi else guess - step
    res = minimize(
        cost,
        x0=np.array([guess]),
        method="Nelder-Mead",
        bounds=[(lo, hi)],
        options={
            "xatol": cfg["xatol"],
            "fatol": cfg["fatol"],
            "maxiter": cfg["maxiter"],
            "initial_simplex": np.array([[guess], [other]]),
        },
    )
    de = float(np.clip(res.x[0], lo, hi))
    f = float(res.fun)
    de, f, n = _snap(de, f, lo, hi, cfg["snap"], x0, horizon, T, n_pred, t0, params, table, mode)
    return de, f, count[0] + n, count[1]


def compute_nominal(
    aircraft,
    trajectory,
    T,
    samples,
    horizon,
    method="bounded",
    bounds=(-0.25, 0.25),
    tol=None,
    progress=False,
    nominal_section=None,
):
    """Eq. (31): the nominal elevator δE_nom(kT) and state, by receding-horizon search (Fig. 2).

    For k = 0 … K−1: from the nominal state x(kT), find the δE in ``bounds`` that, held over samples
    k … k+N−1 with δA = δR = 0, minimises [Z((k+N)T) − Z_nom((k+N)T)]²; apply it for one period to get
    x((k+1)T). The first sample's search starts from the trim elevator, every later one from the
    previous solution.

    Parameters
    ----------
    aircraft : msev_cli.plant.Aircraft
        Provides ``params``, ``n_sub`` and ``trim``.
    trajectory : msev_cli.trajectory.Trajectory
        Z_nom and the initial state.
    T : float
        Sampling period (s).
    samples : int
        K, the number of control samples.
    horizon : int
        N >= 1.
    method : {"bounded", "secant", "nelder-mead"}
        The optimiser (overridden by ``nominal_section["method"]`` when that is given).
    bounds : (float, float)
        Elevator bounds (rad).
    tol : float or None
        ``xatol``, the optimiser's tolerance on δE (rad); default 1e-5.
    progress : bool
        Show a tqdm bar on stderr (only when stderr is a terminal).
    nominal_section : Mapping or None
        A full ``nominal`` section; when given it supersedes ``method``, ``bounds`` and ``tol``.

    Returns
    -------
    NominalResult
        With ``status`` ``"ok"``, ``"infeasible"`` or ``"failed"`` and the matching ``warnings``.
        The infeasibility rule (``infeasible_run``) is applied here with ``on_infeasible="warn"``
        unless the section says ``"error"``.
    """
    if nominal_section is None:
        nominal_section = {"method": method, "bounds": list(bounds)}
        if tol is not None:
            nominal_section["xatol"] = tol
    cfg = validate(nominal_section)
    result = _compute(aircraft, trajectory, T, samples, horizon, cfg, progress)
    return check_feasibility(result, cfg["infeasible_run"], cfg["on_infeasible"])


def _plant_substeps(aircraft, T):
    """RK4 substeps per period of the plant itself at sampling period ``T``."""
    return int(aircraft.n_substeps(T))


def _sample_search(cfg, horizon, T, n_pred, params, table, mode):
    """The search of one sample of eq. (31) for ``cfg["method"]``.

    Returns ``search(x, t, guess, slope) -> (de, nfev, npen, slope)``: from the nominal state ``x``
    at time ``t``, warm-started at ``guess`` (and, for ``secant``, the previous ``slope``), the
    elevator, the cost evaluations, those that left the plant's domain, and the next slope.
    ``secant`` falls back to ``bounded`` where it gives up.
    """
    lo, hi = cfg["bounds"]
    xatol, maxiter, snap = cfg["xatol"], cfg["maxiter"], cfg["snap"]

    def bounded(x, t, guess, slope):
        de, _, n, npen = bounded_search(
            guess, lo, hi, cfg["window"], xatol, maxiter, snap, x, horizon, T, n_pred, t, params,
            table, mode,
        )  # fmt: skip
        return de, n, npen, slope

    def secant(x, t, guess, slope):
        de, _, n, slope, converged = secant_search(
            guess, slope, lo, hi, xatol, maxiter, snap, x, horizon, T, n_pred, t, params, table,
            mode,
        )  # fmt: skip
        if converged:
            return de, n, 0, slope
        de, n2, npen, _ = bounded(x, t, guess, slope)
        return de, n + n2, npen, slope

    def nelder_mead(x, t, guess, slope):
        de, _, n, npen = _nelder_mead(cfg, x, t, guess, horizon, T, n_pred, params, table, mode)
        return de, n, npen, slope

    return {"bounded": bounded, "secant": secant, "nelder-mead": nelder_mead}[cfg["method"]]


def _compute(aircraft, trajectory, T, samples, horizon, cfg, progress):
    T, K, N = _validate_run(T, samples, horizon)
    params = np.ascontiguousarray(aircraft.params, dtype=np.float64)
    n_sub = _plant_substeps(aircraft, T)
    n_pred = n_sub if cfg["n_sub"] is None else cfg["n_sub"]
    table = trajectory.table()
    mode = trajectory.mode
    x0, trim = trajectory.initial_trim(aircraft)
    lo, hi = cfg["bounds"]

    xs = np.full((K + 1, 12), np.nan)
    us = np.zeros((K, 3))
    evals = np.zeros(K, dtype=np.int64)
    limited = np.zeros(K, dtype=np.bool_)
    xs[0] = x0
    guess = min(max(float(np.asarray(trim.u)[_st.DE]), lo), hi)
    slope = np.nan  # secant: estimated by a finite difference at the first sample
    code0 = int(_integrate.domain_error(x0, params))
    fail_k, code = (0, code0) if code0 else (-1, 0)
    search = _sample_search(cfg, N, T, n_pred, params, table, mode)
    wind = np.zeros(3)
    with _progress_bar(K, progress, f"nominal N={N}") as bar:
        for k in range(K if fail_k < 0 else 0):
            de, evals[k], npen, slope = search(xs[k], k * T, guess, slope)
            limited[k] = npen > 0
            us[k, _st.DE] = de
            x_next = _integrate.step(xs[k], us[k], T, n_sub, k * T, wind, params)
            code = int(_integrate.domain_error(x_next, params))
            if code:
                fail_k = k
                break
            xs[k + 1] = x_next
            guess = de
            bar.update()
    status, failure, failure_step, msgs = "ok", None, None, []
    if fail_k >= 0:
        reason = _integrate.DOMAIN_REASONS.get(int(code), f"domain error code {int(code)}")
        status, failure_step = "failed", int(fail_k)
        if code0:
            failure = f"the initial (trimmed) state is outside the aircraft's domain: {reason}"
            xs[1:] = np.nan
            us[:] = np.nan
        else:
            failure = (
                f"the nominal state left the aircraft's domain during sample k = {fail_k} "
                f"(t = {fail_k * T:.1f}–{(fail_k + 1) * T:.1f} s) with δE = "
                f"{us[fail_k, _st.DE]:+.4f} rad: {reason}"
            )
            us[fail_k + 1 :, :] = np.nan
        msgs.append(failure)
    if mode == _trajectory.ALONG_X:
        z_des = trajectory.z_nom(xs[:, _st.X])
    else:
        z_des = trajectory.z_nom(np.arange(K + 1) * T)
    z_des = np.where(np.isfinite(xs[:, _st.Z]), z_des, np.nan)
    return NominalResult(
        x=xs,
        u=us,
        z_desired=z_des,
        deflection=xs[:, _st.Z] - z_des,
        evaluations=evals,
        domain_limited=limited,
        horizon=N,
        method=cfg["method"],
        bounds=(lo, hi),
        T=T,
        status=status,
        warnings=msgs,
        failure=failure,
        failure_step=failure_step,
    )


# --------------------------------------------------------------------------------------------------
# the cache


def _plant_identity(aircraft, T):
    """What of the aircraft enters the key: its parameter vector, substeps and config, if any."""
    params = np.ascontiguousarray(aircraft.params, dtype=np.float64)
    ident = {
        "params_sha256": hashlib.sha256(params.tobytes()).hexdigest(),
        "params_len": int(params.size),
        "n_sub": _plant_substeps(aircraft, T),
    }
    config = getattr(aircraft, "config", None)
    if config is not None:
        ident["config"] = _plain(config)
    return ident


def _plain(obj):
    """A JSON-able copy: mappings with string keys, lists, floats/ints/str/bool/None."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return repr(float(obj))
    if obj is None or isinstance(obj, str):
        return obj
    return repr(obj)


def cache_key(aircraft, trajectory, T, samples, horizon, nominal_section):
    """SHA-256 key of everything the nominal solution depends on, and nothing else.

    The key hashes: the cache format :data:`CACHE_FORMAT`; the plant (parameter vector, substeps,
    its configuration mapping when the aircraft exposes ``.config``, and a fingerprint of the plant's
    and this module's source code); the validated trajectory section; T; N; K; and the optimiser
    settings (:data:`OPTIMISER_KEYS` of the validated nominal section). ``infeasible_run`` and
    ``on_infeasible`` are not in it: they are applied to the cached arrays after loading.

    Returns
    -------
    str
        64 hex digits.
    """
    T, K, N = _validate_run(T, samples, horizon)
    cfg = validate(nominal_section)
    payload = {
        "format": CACHE_FORMAT,
        "plant": _plant_identity(aircraft, T),
        "code": code_fingerprint(),
        "trajectory": _plain(trajectory.config),
        "T": repr(T),
        "horizon": N,
        "samples": K,
        "optimiser": _plain({k: cfg[k] for k in OPTIMISER_KEYS}),
    }
    return content_key(payload)


def cache_path(cache_dir, key):
    """The cache file for ``key`` under ``cache_dir``."""
    return Path(cache_dir) / f"nominal-{key}.npz"


def save_result(path, result, key):
    """Write ``result`` to ``path`` atomically: a temporary file in the same directory, then
    :func:`os.replace`. Concurrent writers of the same key each replace the file whole."""
    meta = {
        "key": key,
        "format": CACHE_FORMAT,
        "horizon": result.horizon,
        "method": result.method,
        "bounds": list(result.bounds),
        "T": result.T,
        "status": result.status,
        "warnings": [w for w in result.warnings if not w.startswith("infeasible trajectory")],
        "failure": result.failure,
        "failure_step": result.failure_step,
    }
    atomic_savez(
        path,
        x=result.x,
        u=result.u,
        z_desired=result.z_desired,
        deflection=result.deflection,
        evaluations=result.evaluations,
        domain_limited=result.domain_limited,
        meta=np.array(json.dumps(meta)),
    )


def load_result(path, key=None):
    """Read a cached result; ``None`` if it is missing, unreadable or for another key."""
    data = load_npz(path)
    if data is None:
        return None
    try:
        meta = json.loads(str(data["meta"]))
        if meta.get("format") != CACHE_FORMAT or (key is not None and meta.get("key") != key):
            return None
        status = meta["status"] if meta["status"] == "failed" else "ok"
        return NominalResult(
            x=data["x"],
            u=data["u"],
            z_desired=data["z_desired"],
            deflection=data["deflection"],
            evaluations=data["evaluations"],
            domain_limited=data["domain_limited"],
            horizon=int(meta["horizon"]),
            method=meta["method"],
            bounds=tuple(meta["bounds"]),
            T=float(meta["T"]),
            status=status,
            warnings=list(meta["warnings"]),
            failure=meta["failure"],
            failure_step=meta["failure_step"],
        )
    except (ValueError, KeyError, TypeError, json.JSONDecodeError):
        return None


def load_or_compute_nominal(
    aircraft, trajectory, T, samples, horizon, nominal_section, cache_dir, progress=False
):
    """The nominal solution from the cache under ``cache_dir``, or computed and stored there.

    Parameters
    ----------
    aircraft, trajectory, T, samples, horizon
        As in :func:`compute_nominal`.
    nominal_section : Mapping or None
        The ``nominal`` configuration section (validated here).
    cache_dir : str, os.PathLike or None
        The cache directory (top-level ``cache_dir``, default ``runs/.cache``); created if missing.
        ``None`` disables the cache.
    progress : bool
        Progress bar while computing.

    Returns
    -------
    (NominalResult, bool)
        The result and whether it came from the cache (``cache_hit``).
    """
    cfg = validate(nominal_section)
    if cache_dir is None:
        result = _compute(aircraft, trajectory, T, samples, horizon, cfg, progress)
        return check_feasibility(result, cfg["infeasible_run"], cfg["on_infeasible"]), False
    key = cache_key(aircraft, trajectory, T, samples, horizon, cfg)
    path = cache_path(cache_dir, key)
    result = load_result(path, key) if path.exists() else None
    hit = result is not None
    if not hit:
        result = _compute(aircraft, trajectory, T, samples, horizon, cfg, progress)
        save_result(path, result, key)
    return check_feasibility(result, cfg["infeasible_run"], cfg["on_infeasible"]), hit


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
drop_stale_kernels(deflection_cost)
