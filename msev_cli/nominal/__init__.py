"""The nominal control of eq. (31) and Fig. 2: a receding-horizon search over a held elevator.

At each sample k, starting from the current nominal state, the elevator δE is held constant over the N
samples k … k+N−1 and chosen to minimise the squared deflection of Z at (k+N)T from the trajectory::

    δE_nom(kT) = argmin_{lo ≤ δE ≤ hi} [Z((k+N)T) − Z_nom((k+N)T)]²,   δA = δR = 0.

Only the first sample is applied: the nominal state advances by one period with that δE (through the
aircraft's thrust rule and lateral inner loop, with the plant's own substeps), and the search starts
again at k+1 from there, warm-started from the solution at k.

What is here is what every plant kind shares; each kind's prediction and its search over K
samples live with the kind (:mod:`msev_cli.plant.aircraft.nominal`, compiled;
:mod:`msev_cli.plant.jsbsim.nominal`, on JSBSim's forked copies). This package never imports a plant.

Search
    :mod:`~msev_cli.nominal.search`: the optimisers of one sample on a plant's cost ``cost(δE)``.
    ``method="bounded"`` (default): Brent's bounded minimisation, SciPy's
    ``minimize_scalar(method="bounded")``, over a window of half-width ``window`` around the
    previous sample's solution; if the optimum lands on an edge of the window that is not a
    bound, again over the full bounds. ``method="secant"``: a bounded secant iteration on the
    signed deflection from the previous solution and slope, with ``bounded`` as its fallback;
    its rules are :mod:`~msev_cli.nominal.secant`'s compiled step, which each plant drives on
    its own deflection.
    ``method="nelder-mead"`` (the paper's choice): :func:`scipy.optimize.minimize` with
    ``method="Nelder-Mead"`` and bounds, from the previous solution with an initial simplex of
    width ``simplex_step``. Every method ends with the same check: a solution within ``snap`` of
    a bound is compared with the bound itself and replaced by it if no worse, so that "on a
    bound" is exact. A candidate whose prediction leaves the plant's domain costs
    :data:`~msev_cli.nominal.search.PENALTY`.
Infeasibility
    :mod:`~msev_cli.nominal.result`: runs of at least ``infeasible_run`` consecutive samples
    whose optimum sits on a bound or is limited by the plant's domain become warnings
    (``status="infeasible"``), or an error with ``on_infeasible="error"``; a nominal state that
    leaves the domain stops the computation (``status="failed"``).
Cache
    :mod:`~msev_cli.nominal.store`: results under ``cache_dir`` as ``nominal-<key>.npz``, keyed
    by :func:`~msev_cli.nominal.store.search_key` of what the plant kind names, written
    atomically (temporary file in the same directory, then :func:`os.replace`), so parallel jobs
    computing the same key are safe.
Settings
    :mod:`~msev_cli.nominal.settings`: the configuration section, validated once by the run
    schema, without numba. The names below are loaded when first used, so that
    ``from msev_cli.nominal import validate`` loads neither numba nor SciPy.

See ``docs/nominal.md`` for the tolerances and measured behaviour.
"""

from ..lazy import lazy_namespace

_HOMES = {
    "DEFAULTS": "settings",
    "METHODS": "settings",
    "validate": "settings",
    "NominalResult": "result",
    "check_feasibility": "result",
    "PENALTY": "search",
    "cost_search": "search",
    "CACHE_FORMAT": "store",
    "load_or_compute": "store",
    "search_key": "store",
}


__all__, __getattr__, __dir__ = lazy_namespace(__name__, _HOMES)
