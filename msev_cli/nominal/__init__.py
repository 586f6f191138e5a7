"""The nominal control of eq. (31) and Fig. 2: a receding-horizon search over a held elevator.

At each sample k, starting from the current nominal state, the elevator δE is held constant over the N
samples k … k+N−1 and chosen to minimise the squared deflection of Z at (k+N)T from the trajectory::

    δE_nom(kT) = argmin_{lo ≤ δE ≤ hi} [Z((k+N)T) − Z_nom((k+N)T)]²,   δA = δR = 0.

Only the first sample is applied: the nominal state advances by one period with that δE (through the
aircraft's thrust rule and lateral inner loop, with the plant's own substeps), and the search starts
again at k+1 from there, warm-started from the solution at k.

Prediction
    The hot loop, "integrate N samples from x with δE held, return the squared deflection", is the
    compiled :func:`~msev_cli.nominal.kernels.deflection_cost`, which calls the plant's compiled
    :func:`~msev_cli.plant.integrate.step` with ``n_sub`` steps of the plant's integrator per
    period (``nominal.n_sub``; the default ``null`` uses the plant's own, 5 DOP853 steps). A
    candidate whose prediction leaves the plant's domain (stall, minimum airspeed, NaN) costs
    :data:`~msev_cli.nominal.kernels.PENALTY`.
Search
    ``method="bounded"`` (default): Brent's bounded minimisation, SciPy's
    ``minimize_scalar(method="bounded")`` (:func:`~msev_cli.nominal.search.fminbound`) on the
    compiled cost, over a window of half-width ``window`` around the previous sample's solution;
    if the optimum lands on an edge of the window that is not a bound, again over the full
    bounds. ``method="secant"``: :func:`~msev_cli.nominal.kernels.secant_search`, a compiled
    bounded secant iteration on the signed deflection from the previous solution and slope, with
    ``bounded`` as its fallback. ``method="nelder-mead"`` (the paper's choice):
    :func:`scipy.optimize.minimize` with ``method="Nelder-Mead"`` and bounds, from the previous
    solution with an initial simplex of width ``simplex_step``. Every method ends with the same
    check: a solution within ``snap`` of a bound is compared with the bound itself and replaced
    by it if no worse, so that "on a bound" is exact.
Infeasibility
    Runs of at least ``infeasible_run`` consecutive samples whose optimum sits on a bound or is
    limited by the plant's domain become warnings (``status="infeasible"``), or an error with
    ``on_infeasible="error"``; a nominal state that leaves the domain stops the computation
    (``status="failed"``).
Cache
    :func:`load_or_compute_nominal` stores results under ``cache_dir`` as ``nominal-<key>.npz``, keyed by
    :func:`cache_key`, and writes them atomically (temporary file in the same directory, then
    :func:`os.replace`), so parallel jobs computing the same key are safe.

The package's modules: :mod:`~msev_cli.nominal.settings` (the configuration section, without
numba), :mod:`~msev_cli.nominal.kernels` (the compiled objective of eq. (31) and the compiled
secant search), :mod:`~msev_cli.nominal.search` (the search over K samples),
:mod:`~msev_cli.nominal.result` (the result and its feasibility checks) and
:mod:`~msev_cli.nominal.store` (the cache). The names below are loaded when first used, so that
``from msev_cli.nominal import validate`` loads neither numba nor SciPy.

Validation happens once: the run schema validates the ``nominal`` section and the run-level
``T``, ``samples`` and ``horizon``, and :func:`load_or_compute_nominal` and :func:`cache_key`
trust them; :func:`compute_nominal`, the entry point for plain arguments, validates its own.

See ``docs/nominal.md`` for the tolerances and measured behaviour.
"""

from ..lazy import lazy_namespace

__all__ = [
    "CACHE_FORMAT",
    "DEFAULTS",
    "METHODS",
    "NominalResult",
    "cache_key",
    "check_feasibility",
    "compute_nominal",
    "load_or_compute_nominal",
    "validate",
]

_HOMES = {
    "DEFAULTS": "settings",
    "METHODS": "settings",
    "validate": "settings",
    "NominalResult": "result",
    "check_feasibility": "result",
    "compute_nominal": "search",
    "CACHE_FORMAT": "store",
    "cache_key": "store",
    "load_or_compute_nominal": "store",
}


__getattr__, __dir__ = lazy_namespace(__name__, _HOMES, __all__)
