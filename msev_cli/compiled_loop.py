"""The loop of Fig. 1 compiled, for the cases that a Monte Carlo study runs by the thousand.

:func:`msev_cli.simulate.run_case` is the loop: plain Python, one call per step into the plant
and the controller, whichever they are. For the MSEV controller (acting on the predicted state
x̂(k)) on the aircraft in calm air, :func:`run_case_compiled` runs the same steps in one compiled
kernel, :func:`run_steps`, which calls the same compiled functions in the same order:

1. y(k) = Z(k) − Z_ref(k) + e_m(k), with the checks of a non-finite output and of ``max_error``;
2. eq. (12), :func:`~msev_cli.estimation.rels_update`;
3. eqs. (5) and (8) when Θ̂ changed, with D̂ projected,
   :func:`~msev_cli.controllers.kernels.rebuild_model`, and the gain of eq. (3b),
   :func:`~msev_cli.controllers.kernels.single_input_gain`;
4. Δu(k) = M x̂(k), bounded by ``du_max``, plus the excitation;
5. the plant's sample, :func:`~msev_cli.plant.aircraft.integrate.loop_step`;
6. eq. (4), :func:`~msev_cli.innovations.predict_state`.

So it writes bitwise the datasets, events, status, failed step and reason of the Python loop
(``tests/test_compiled_loop.py`` checks it on every case of the default experiment and on failing
ones). The controller's wall time per step (``step_seconds``) is not measured here: it is NaN.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .controllers.kernels import rebuild_model, single_input_gain, state_feedback
from .estimation import _push, rels_update
from .innovations import predict_state
from .plant.aircraft.integrate import loop_step
from .state import Z

__all__ = ["run_case_compiled", "run_steps"]

# what run_steps returns beside the step
DONE, NONFINITE_OUTPUT, MAX_ERROR, NONFINITE_DU, DOMAIN = range(5)
# the entries of its counts
STEP, CLIPS, D_PROJECTIONS, GUARDS, ACTED_D, ACTED_GUARD, DOMAIN_CODE = range(7)


@njit(cache=True)
def run_steps(loop, plant, est, law, logs, counts):
    """The K steps of the loop of Fig. 1 (compiled), until the end or a failure.

    Parameters
    ----------
    loop : tuple
        (e_m, excitation, du_max, max_error): the noise and excitation sequences and the bounds.
    plant : tuple
        (x, u, nominal u, saturated, params, wind, T, substeps, remember, memory, known, failed,
        Z_ref): the arguments of :func:`~msev_cli.plant.aircraft.integrate.loop_step` and the reference.
    est : tuple
        The arguments of :func:`~msev_cli.estimation.rels_update` but y(k).
    law : tuple
        (project_d, model Θ̂, Φ, Ψ, Γ, projected D̂, feedback, W, S, U, guard on, denominator_min,
        gain, x̂).
    logs : tuple
        (y, u, Δu, tracking error, Θ̂, ε, gain, x̂), the per-step datasets, written at each step
        that completes.
    counts : ndarray of int64
        Indexed by :data:`STEP` (the step running), :data:`CLIPS` … :data:`DOMAIN_CODE`.

    Returns
    -------
    k : int
        The step reached.
    why : int
        :data:`DONE` or the failure.
    """
    e_m, excitation, bound, limit = loop
    x, u, nominal_u, saturated, params, wind, T, n_sub, remember, memory, known, failed, z_ref = (
        plant
    )
    theta, P, y_hist, u_hist, e_hist, adapt, forgetting, posterior, max_trace, reset_trace, p0, events = est  # fmt: skip
    project_d, model_theta, phi, psi, gamma, d, feedback, W, S, U, guard, guard_min, gain, xhat = (
        law
    )
    y_log, u_log, du_log, e_log, theta_log, eps_log, gain_log, xhat_log = logs
    for k in range(y_log.size):
        counts[STEP] = k
        y_true = x[k, Z] - z_ref[k]
        if not np.isfinite(y_true):
            return k, NONFINITE_OUTPUT
        if abs(y_true) > limit:
            return k, MAX_ERROR
        y = y_true + e_m[k]
        eps = rels_update(theta, P, y_hist, u_hist, e_hist, y, adapt, forgetting, posterior,
                          max_trace, reset_trace, p0, events)  # fmt: skip
        status = rebuild_model(theta, project_d, model_theta, phi, psi, gamma, d)
        if status:
            denom = single_input_gain(phi, psi, W, S, U, gain)
            guarded = guard and not denom > guard_min
            if guarded:
                gain[:] = 0.0
            counts[ACTED_D], counts[ACTED_GUARD] = status == 2, guarded
        counts[D_PROJECTIONS] += counts[ACTED_D]
        counts[GUARDS] += counts[ACTED_GUARD]
        du = state_feedback(gain, xhat) if feedback else 0.0
        if not np.isfinite(du):
            return k, NONFINITE_DU
        if abs(du) > bound:
            du = bound if du > 0 else -bound
            counts[CLIPS] += 1
        v = du + excitation[k]
        code, u_dev = loop_step(k, v, x, u, nominal_u, saturated, params, wind, T, n_sub,
                                remember and v == 0.0, memory, known, failed)  # fmt: skip
        if code:
            counts[DOMAIN_CODE] = code
            return k, DOMAIN
        _push(u_hist, u_dev)
        y_log[k], u_log[k], du_log[k], e_log[k], eps_log[k] = y, u_dev, du, y_true, eps
        theta_log[k] = theta
        gain_log[k] = gain
        xhat_log[k] = xhat
        xhat[:] = predict_state(xhat, phi, psi, gamma, y, u_dev)
    return y_log.size, DONE


def run_case_compiled(plant, controller, e_m, excitation, du_max, max_error, arr):
    """The loop of :func:`msev_cli.simulate.run_case` over a started plant, in :func:`run_steps`,
    where the plant and the controller both offer their compiled arguments (``compiled_args()``
    not None).

    Parameters
    ----------
    plant, controller
        A started plant and a controller.
    e_m, excitation : ndarray, shape (K,)
    du_max, max_error : float
        The bounds (inf: none).
    arr : dict
        The per-step datasets, allocated NaN, written in place.

    Returns
    -------
    (status, failed_step, reason, clips) or None
        As the Python loop records them; None where the case cannot run compiled (nothing run).
    """
    plant_args = getattr(plant, "compiled_args", lambda: None)()
    law_args = getattr(controller, "compiled_args", lambda: None)()
    if plant_args is None or law_args is None:
        return None
    est, law = law_args
    names = ("y", "u_dev", "du", "tracking_error", "theta", "eps", "gain", "xhat")
    logs = tuple(arr[name] for name in names)
    loop = (e_m, excitation, float(du_max), float(max_error))
    counts = np.zeros(7, dtype=np.int64)
    status, failed_step, reason = "complete", -1, ""
    try:
        k, why = run_steps(loop, plant_args, est, law, logs, counts)
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
        status, failed_step, reason = "failed", int(counts[STEP]), f"{type(exc).__name__}: {exc}"
    else:
        if why == NONFINITE_OUTPUT:
            status, failed_step, reason = "failed", k, "non-finite plant output"
        elif why == MAX_ERROR:
            error = abs(plant.output(k))
            reason = f"|tracking error| {error:.4g} exceeds max_error {max_error:g}"
            status, failed_step = "failed", k
        elif why == NONFINITE_DU:
            status, failed_step, reason = "failed", k, "non-finite control correction"
        elif why == DOMAIN:
            failure = plant.domain_failure(k, int(counts[DOMAIN_CODE]))
            status, failed_step, reason = "failed", failure.step, failure.reason
    controller.compiled_finish(int(counts[D_PROJECTIONS]), int(counts[GUARDS]))
    return status, failed_step, reason, int(counts[CLIPS])


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
