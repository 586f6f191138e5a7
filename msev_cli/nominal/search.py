"""The search of eq. (31), sample by sample (Fig. 2), with the method the section names.

See :mod:`msev_cli.nominal` for the methods; the compiled objective is in
:mod:`msev_cli.nominal.kernels`, whose argument order the searches here keep (their own settings,
then the prediction arguments ``t0, x0, params, T, n_sub, horizon`` and the trajectory ``table,
mode``). SciPy's optimisers are imported inside the functions that use them.

:func:`compute_nominal` is the entry point for plain arguments (a notebook, a test, a benchmark):
it validates them once. :func:`run_search` trusts validated ones (the run schema's, through
:func:`msev_cli.nominal.store.load_or_compute_nominal`).
"""

from __future__ import annotations

import sys

import numpy as np

from ..plant import integrate as _integrate
from ..plant import state as _st
from .kernels import PENALTY, deflection_cost, secant_search, snap_to_bound
from .result import check_feasibility, finished_result
from .settings import validate, validate_run

__all__ = [
    "bounded_search",
    "bounded_search_cost",
    "compute_nominal",
    "cost_search",
    "fminbound",
    "fminbound_cost",
    "nelder_mead_cost",
    "run_search",
    "secant_search_cost",
    "snap_cost",
]


def fminbound_cost(cost, a, b, xatol, maxfun):
    """Brent's bounded minimisation of ``cost(δE)`` over [a, b], counting the evaluations that
    left the plant's domain (cost :data:`~msev_cli.nominal.kernels.PENALTY`).

    :func:`scipy.optimize.minimize_scalar` with ``method="bounded"`` (``xatol``, ``maxiter =
    maxfun``). Returns ``(xf, fx, nfev, npen)``: the minimiser, its cost, the evaluations, and
    those that left the domain.
    """
    from scipy.optimize import minimize_scalar

    penalised = [0]

    def counted(de):
        f = cost(de)
        penalised[0] += f >= PENALTY
        return f

    res = minimize_scalar(
        counted, bounds=(a, b), method="bounded", options={"xatol": xatol, "maxiter": maxfun}
    )
    return float(res.x), float(res.fun), int(res.nfev), penalised[0]


def fminbound(a, b, xatol, maxfun, t0, x0, params, T, n_sub, horizon, table, mode):
    """Brent's bounded minimisation of the cost of eq. (31) over δE in [a, b].

    :func:`fminbound_cost` on the compiled :func:`~msev_cli.nominal.kernels.deflection_cost`.

    Parameters
    ----------
    a, b : float
        The interval (rad).
    xatol : float
        Tolerance on δE (rad).
    maxfun : int
        Largest number of iterations.
    t0, x0, params, T, n_sub, horizon, table, mode
        The prediction and the trajectory, as in
        :func:`~msev_cli.nominal.kernels.deflection_cost`.

    Returns
    -------
    xf, fx : float
        The minimiser and its cost.
    nfev : int
        Cost evaluations.
    npen : int
        Evaluations whose prediction left the plant's domain (cost
        :data:`~msev_cli.nominal.kernels.PENALTY`).
    """

    def cost(de):
        return deflection_cost(de, t0, x0, params, T, n_sub, horizon, table, mode)

    return fminbound_cost(cost, a, b, xatol, maxfun)


def snap_cost(cost, de, f, lo, hi, snap):
    """:func:`~msev_cli.nominal.kernels.snap_to_bound` for a Python ``cost(δE)``: a solution
    within ``snap`` of a bound is replaced by the bound when that is no worse. Returns
    ``(de, f, nfev)``."""
    n = 0
    for bound in (lo, hi):
        if abs(de - bound) <= snap and de != bound:
            fb = cost(bound)
            n += 1
            if fb <= f:
                de, f = bound, fb
    return de, f, n


def bounded_search_cost(cost, guess, lo, hi, window, xatol, maxfun, snap_fn):
    """Eq. (31) at one sample by the warm-started bounded method, for any ``cost(δE)``.

    :func:`fminbound_cost` over ``[guess − window, guess + window] ∩ [lo, hi]``; if the minimiser
    is within ``10 xatol`` of an edge of that window that is not a bound, again over ``[lo, hi]``
    (the better of the two is kept); then ``snap_fn(de, f) -> (de, f, nfev)`` (the snap to a
    bound). Returns ``(de, f, nfev, npen)`` as :func:`bounded_search` does.
    """
    a = max(lo, guess - window)
    b = min(hi, guess + window)
    de, f, n, npen = fminbound_cost(cost, a, b, xatol, maxfun)
    edge = 10.0 * xatol
    if (a > lo and de - a <= edge) or (b < hi and b - de <= edge):
        de2, f2, n2, p2 = fminbound_cost(cost, lo, hi, xatol, maxfun)
        n += n2
        npen += p2
        if f2 <= f:
            de = de2
            f = f2
    de, f, n3 = snap_fn(de, f)
    return de, f, n + n3, npen


def bounded_search(
    guess, lo, hi, window, xatol, maxfun, snap, t0, x0, params, T, n_sub, horizon, table, mode
):
    """Eq. (31) at one sample by the warm-started bounded method.

    :func:`bounded_search_cost` on the compiled cost of the aircraft, with the compiled
    :func:`~msev_cli.nominal.kernels.snap_to_bound`.

    Parameters
    ----------
    guess : float
        Centre of the window (rad): the previous sample's solution.
    lo, hi : float
        The elevator bounds (rad).
    window : float
        Half-width of the warm-start window (rad).
    xatol, maxfun : float, int
        As in :func:`fminbound`.
    snap : float
        As in :func:`~msev_cli.nominal.kernels.snap_to_bound`.
    t0, x0, params, T, n_sub, horizon, table, mode
        As in :func:`fminbound`.

    Returns
    -------
    de, f : float
        The elevator (rad) and its cost (m²).
    nfev : int
        Cost evaluations.
    npen : int
        Evaluations whose prediction left the plant's domain.
    """
    args = (t0, x0, params, T, n_sub, horizon, table, mode)

    def cost(de):
        return deflection_cost(de, *args)

    def snap_fn(de, f):
        return snap_to_bound(de, f, lo, hi, snap, *args)

    return bounded_search_cost(cost, guess, lo, hi, window, xatol, maxfun, snap_fn)


def nelder_mead_cost(cfg, guess, cost, snap_fn):
    """Eq. (31) at one sample by Nelder–Mead (SciPy, with bounds), from ``guess``, for any
    ``cost(δE)``.

    The initial simplex is ``[guess, guess ± simplex_step]``; the search stops when the simplex is
    within ``xatol`` in δE and ``fatol`` in cost; then ``snap_fn(de, f)``. Returns ``(de, f, nfev,
    npen)`` as :func:`bounded_search` does.
    """
    from scipy.optimize import minimize

    lo, hi = cfg["bounds"]
    count = [0, 0]

    def counted(v):
        count[0] += 1
        f = cost(float(v[0]))
        count[1] += f >= PENALTY
        return f

    step = cfg["simplex_step"]
    other = guess + step if guess + step <= hi else guess - step
    res = minimize(
        counted,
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
    de, f, n = snap_fn(de, f)
    return de, f, count[0] + n, count[1]


def _nelder_mead(cfg, guess, t0, x0, params, T, n_sub, horizon, table, mode):
    """Eq. (31) at one sample by Nelder–Mead: :func:`nelder_mead_cost` on the aircraft's
    compiled cost. Returns ``(de, f, nfev, npen)`` as :func:`bounded_search` does."""
    args = (t0, x0, params, T, n_sub, horizon, table, mode)
    lo, hi = cfg["bounds"]

    def cost(de):
        return deflection_cost(de, *args)

    def snap_fn(de, f):
        return snap_to_bound(de, f, lo, hi, cfg["snap"], *args)

    return nelder_mead_cost(cfg, guess, cost, snap_fn)


def secant_search_cost(deflection, guess, slope, lo, hi, xatol, maxfun, snap_fn):
    """The bounded secant iteration of :func:`~msev_cli.nominal.kernels.secant_search`, for a
    Python ``deflection(δE)`` (NaN outside the domain) instead of the compiled one.

    The same steps and stopping rules, operation for operation (``tests/test_jsbsim.py`` checks
    that both give the same bits on the aircraft); the compiled kernel stays the aircraft's, for
    speed. ``snap_fn(de, f) -> (de, f, nfev)`` snaps the solution to a bound. Returns ``(de, f,
    nfev, slope, converged)`` as the kernel does.
    """
    a = guess
    ea = deflection(a)
    n = 1
    ok = np.isfinite(ea)
    s = slope
    if ok and not (np.isfinite(s) and s != 0.0):
        h = 1e-3 if a + 1e-3 <= hi else -1e-3
        eh = deflection(a + h)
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
        eb = deflection(b)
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
    de, f, n3 = snap_fn(best, ebest * ebest)
    return de, f, n + n3, s, True


def cost_search(cfg, deflection):
    """The search of one sample of eq. (31) for ``cfg["method"]`` on a Python
    ``deflection(δE)`` (m; NaN when the prediction leaves the plant's domain): for a plant
    without the compiled prediction (JSBSim's).

    Returns ``search(guess, slope) -> (de, nfev, npen, slope)`` as the functions of
    :func:`_sample_search` do (without their ``t, x``: the deflection closes over the state).
    ``secant`` falls back to ``bounded`` where it gives up.
    """
    lo, hi = cfg["bounds"]
    xatol, maxiter, snap = cfg["xatol"], cfg["maxiter"], cfg["snap"]

    def cost(de):
        e = deflection(de)
        return PENALTY if not np.isfinite(e) else e * e

    def snap_fn(de, f):
        return snap_cost(cost, de, f, lo, hi, snap)

    def bounded(guess, slope):
        de, _, n, npen = bounded_search_cost(
            cost, guess, lo, hi, cfg["window"], xatol, maxiter, snap_fn
        )
        return de, n, npen, slope

    def secant(guess, slope):
        de, _, n, slope, converged = secant_search_cost(
            deflection, guess, slope, lo, hi, xatol, maxiter, snap_fn
        )
        if converged:
            return de, n, 0, slope
        de, n2, npen, _ = bounded(guess, slope)
        return de, n + n2, npen, slope

    def nelder_mead(guess, slope):
        de, _, n, npen = nelder_mead_cost(cfg, guess, cost, snap_fn)
        return de, n, npen, slope

    return {"bounded": bounded, "secant": secant, "nelder-mead": nelder_mead}[cfg["method"]]


def _sample_search(cfg, params, T, n_pred, horizon, table, mode):
    """The search of one sample of eq. (31) for ``cfg["method"]``.

    Returns ``search(t, x, guess, slope) -> (de, nfev, npen, slope)``: from the nominal state ``x``
    at time ``t``, warm-started at ``guess`` (and, for ``secant``, the previous ``slope``), the
    elevator, the cost evaluations, those that left the plant's domain, and the next slope.
    ``secant`` falls back to ``bounded`` where it gives up.
    """
    lo, hi = cfg["bounds"]
    xatol, maxiter, snap = cfg["xatol"], cfg["maxiter"], cfg["snap"]

    def bounded(t, x, guess, slope):
        de, _, n, npen = bounded_search(
            guess, lo, hi, cfg["window"], xatol, maxiter, snap, t, x, params, T, n_pred, horizon,
            table, mode,
        )  # fmt: skip
        return de, n, npen, slope

    def secant(t, x, guess, slope):
        de, _, n, slope, converged = secant_search(
            guess, slope, lo, hi, xatol, maxiter, snap, t, x, params, T, n_pred, horizon, table,
            mode,
        )  # fmt: skip
        if converged:
            return de, n, 0, slope
        de, n2, npen, _ = bounded(t, x, guess, slope)
        return de, n + n2, npen, slope

    def nelder_mead(t, x, guess, slope):
        de, _, n, npen = _nelder_mead(cfg, guess, t, x, params, T, n_pred, horizon, table, mode)
        return de, n, npen, slope

    return {"bounded": bounded, "secant": secant, "nelder-mead": nelder_mead}[cfg["method"]]


def _progress_bar(total, enabled, desc):
    from tqdm.auto import tqdm

    stream = sys.stderr
    on = bool(enabled) and hasattr(stream, "isatty") and stream.isatty()
    return tqdm(total=total, desc=desc, unit="sample", disable=not on, leave=False, file=stream)


def plant_substeps(aircraft, T):
    """Integrator steps per period of the plant itself at sampling period ``T``."""
    return int(aircraft.n_substeps(T))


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

    The entry point for plain arguments: ``T``, ``samples``, ``horizon`` and the settings are
    validated here, once (:func:`msev_cli.nominal.settings.validate`).

    Parameters
    ----------
    aircraft : msev_cli.plant.Aircraft
        Provides ``params``, ``n_substeps`` and ``trim``.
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
    T, samples, horizon = validate_run(T, samples, horizon)
    result = run_search(aircraft, trajectory, T, samples, horizon, cfg, progress)
    return check_feasibility(result, cfg["infeasible_run"], cfg["on_infeasible"])


def run_search(aircraft, trajectory, T, samples, horizon, cfg, progress=False):
    """Eq. (31) over K samples (Fig. 2) from validated arguments, which are trusted.

    The search of :func:`compute_nominal` without its validation and without the infeasibility
    rule (:func:`~msev_cli.nominal.result.check_feasibility`, which the callers apply, also to a
    result loaded from the cache).

    Parameters
    ----------
    aircraft, trajectory
        As in :func:`compute_nominal`.
    T : float
        Sampling period (s), > 0.
    samples, horizon : int
        K >= 1 and N >= 1.
    cfg : dict
        A ``nominal`` section as :func:`msev_cli.nominal.settings.validate` returns it.
    progress : bool
        Show a progress bar (only when stderr is a terminal).

    Returns
    -------
    NominalResult
        ``status`` ``"ok"`` or ``"failed"``.
    """
    K, N = samples, horizon
    params = np.ascontiguousarray(aircraft.params, dtype=np.float64)
    n_sub = plant_substeps(aircraft, T)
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
    search = _sample_search(cfg, params, T, n_pred, N, table, mode)
    wind = np.zeros(3)
    with _progress_bar(K, progress, f"nominal N={N}") as bar:
        for k in range(K if fail_k < 0 else 0):
            de, evals[k], npen, slope = search(k * T, xs[k], guess, slope)
            limited[k] = npen > 0
            us[k, _st.DE] = de
            x_next = _integrate.step(k * T, xs[k], us[k], params, wind, T, n_sub)
            code = int(_integrate.domain_error(x_next, params))
            if code:
                fail_k = k
                break
            xs[k + 1] = x_next
            guess = de
            bar.update()
    failure = None
    if fail_k >= 0:
        reason = _integrate.DOMAIN_REASONS.get(int(code), f"domain error code {int(code)}")
        if code0:
            failure = f"the initial (trimmed) state is outside the aircraft's domain: {reason}"
        else:
            failure = (
                f"the nominal state left the aircraft's domain during sample k = {fail_k} "
                f"(t = {fail_k * T:.1f}–{(fail_k + 1) * T:.1f} s) with δE = "
                f"{us[fail_k, _st.DE]:+.4f} rad: {reason}"
            )
    return finished_result(xs, us, evals, limited, trajectory, T, N, cfg["method"], (lo, hi),
                           fail_k, bool(code0), failure)  # fmt: skip
