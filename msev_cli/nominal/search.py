"""The search of eq. (31) at one sample, for any plant: the optimisers of the ``nominal`` section
on a Python cost ``cost(δE)`` or deflection ``deflection(δE)``.

A plant kind builds its cost (its own prediction over the horizon) and calls these; the aircraft's
compiled prediction and its search over K samples are in
:mod:`msev_cli.plant.aircraft.nominal`, JSBSim's in :mod:`msev_cli.plant.jsbsim.nominal`. SciPy's
optimisers are imported inside the functions that use them.
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = [
    "PENALTY",
    "bounded_search_cost",
    "cost_search",
    "fminbound_cost",
    "nelder_mead_cost",
    "progress_bar",
    "receding_horizon",
    "secant_search_cost",
    "snap_cost",
]

#: Cost of a candidate whose prediction leaves the plant's domain (m²).
PENALTY = 1.0e12


def fminbound_cost(cost, a, b, xatol, maxfun):
    """Brent's bounded minimisation of ``cost(δE)`` over [a, b], counting the evaluations that
    left the plant's domain (cost :data:`PENALTY`).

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


def snap_cost(cost, de, f, lo, hi, snap):
    """:func:`~msev_cli.plant.aircraft.nominal_kernels.snap_to_bound` for a Python ``cost(δE)``: a solution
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


def secant_search_cost(deflection, guess, slope, lo, hi, xatol, maxfun, snap_fn):
    """The bounded secant iteration of :mod:`msev_cli.nominal.secant` for a Python
    ``deflection(δE)`` (m; NaN outside the domain), as the aircraft's compiled
    :func:`~msev_cli.plant.aircraft.nominal_kernels.secant_search` runs it on its compiled one.

    Both drive the same compiled step (:func:`~msev_cli.nominal.secant.secant_tell`), so they
    take the same steps and stop by the same rules (``tests/test_jsbsim.py`` checks that both
    give the same bits on the aircraft). ``snap_fn(de, f) -> (de, f, nfev)`` snaps the solution
    to a bound. Returns ``(de, f, nfev, slope, converged)`` as the kernel does.
    """
    from .secant import ASK, CONVERGED, secant_result, secant_start, secant_tell

    state, de = secant_start(float(guess), float(slope))
    status = ASK
    while status == ASK:
        status, de = secant_tell(state, float(deflection(de)), lo, hi, xatol, maxfun)
    best, f, n, s = secant_result(state)
    if status != CONVERGED:
        return best, f, n, np.nan, False
    de, f, n3 = snap_fn(best, f)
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


def progress_bar(total, enabled, desc):
    """A tqdm bar of ``total`` samples on stderr, shown only when ``enabled`` and stderr is a
    terminal: the console bar, never tqdm's notebook widget (which warns without ipywidgets)."""
    from tqdm import tqdm

    stream = sys.stderr
    on = bool(enabled) and hasattr(stream, "isatty") and stream.isatty()
    return tqdm(total=total, desc=desc, unit="sample", disable=not on, leave=False, file=stream)


def receding_horizon(samples, x0, guess, code0, search, advance, progress=False, desc="nominal"):
    """Eq. (31) over K samples (Fig. 2) on any plant: at each sample k the search from the
    nominal state x(kT), warm-started at the previous solution, then one sample of the plant
    with it.

    Parameters
    ----------
    samples : int
        K.
    x0 : ndarray
        The initial (trimmed) nominal state.
    guess : float
        The first sample's starting point (rad): the trim elevator, within the bounds.
    code0 : int
        The plant's domain code of ``x0`` (0: inside; else nothing is searched).
    search : callable
        ``search(k, x, guess, slope) -> (de, nfev, npen, slope)``: the plant's search of one
        sample (``slope`` NaN at the first, for the secant's finite difference).
    advance : callable
        ``advance(k, x, de) -> (code, x_next)``: the plant over sample k with δE = ``de``, and the
        domain code of the state it reaches (0: inside).
    progress : bool
        A progress bar (:func:`progress_bar`).
    desc : str
        The bar's label.

    Returns
    -------
    xs : ndarray, shape (K + 1, len(x0))
        The nominal states; NaN from the sample after a failure on.
    de : ndarray, shape (K,)
        The elevator of each sample searched (0 after a failure).
    evaluations : ndarray of int, shape (K,)
    limited : ndarray of bool, shape (K,)
        Whether a sample's search met the plant's domain.
    fail_k, code : int
        The sample whose end state left the domain (0 with ``code0``), or -1; its code.
    """
    K = samples
    xs = np.full((K + 1, len(x0)), np.nan)
    de_k = np.zeros(K)
    evaluations = np.zeros(K, dtype=np.int64)
    limited = np.zeros(K, dtype=np.bool_)
    xs[0] = x0
    slope = np.nan
    fail_k, code = (0, code0) if code0 else (-1, 0)
    with progress_bar(K, progress, desc) as bar:
        for k in range(K if fail_k < 0 else 0):
            de, evaluations[k], npen, slope = search(k, xs[k], guess, slope)
            limited[k] = npen > 0
            de_k[k] = de
            code, x_next = advance(k, xs[k], de)
            if code:
                fail_k = k
                break
            xs[k + 1] = x_next
            guess = de
            bar.update()
    return xs, de_k, evaluations, limited, fail_k, code
