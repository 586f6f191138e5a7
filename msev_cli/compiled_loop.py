"""The loop of Fig. 1 compiled, for the cases that a Monte Carlo study runs by the thousand.

:func:`msev_cli.simulate.run_case` is the loop: plain Python, one call per step into the plant
and the controller, whichever they are. For the MSEV controller (acting on the predicted state
x̂(k)) on the aircraft in calm air, :func:`run_case_compiled` runs the same steps in one compiled
kernel, :func:`run_steps`, which calls the same compiled functions in the same order:

1. y(k) = Z(k) − Z_ref(k) + e_m(k), with the checks of a non-finite output and of ``max_error``
   (:func:`~msev_cli.failures.output_failure`);
2. eq. (12), :func:`~msev_cli.estimation.rels_update`;
3. eqs. (5) and (8) when Θ̂ changed, with D̂ projected,
   :func:`~msev_cli.controllers.kernels.rebuild_model`, and the gain of eq. (3b),
   :func:`~msev_cli.controllers.kernels.single_input_gain`;
4. Δu(k) = M x̂(k), checked (:func:`~msev_cli.failures.correction_failure`) and bounded by
   ``du_max`` (:func:`~msev_cli.failures.bound_correction`), plus the excitation;
5. the plant's sample, :func:`~msev_cli.plant.aircraft.integrate.loop_step`;
6. eq. (4), :func:`~msev_cli.innovations.predict_state`.

So it writes bitwise the datasets, events, status, failed step and reason of the Python loop
(``tests/test_compiled_loop.py`` checks it on every case of the default experiment and on failing
ones). The checks are those of the Python loop, compiled from the same source, and a failure's
reason is written by the same function (:mod:`msev_cli.failures`). The controller's wall time per
step (``step_seconds``) is not measured here: it is NaN.

Each party passes its arguments as one named tuple, which numba takes as one argument: the plant
its :class:`~msev_cli.plant.aircraft.integrate.PlantArgs` and the law its
:class:`~msev_cli.controllers.kernels.LawArgs` (their ``compiled_args()``), the loop its
:class:`LoopArgs` and :class:`LoopLogs`. Each type is defined beside the kernels it feeds, in a
module that this one imports, so that an edit of a type is an edit of a source of
:func:`run_steps` for the check of numba's cache (:mod:`msev_cli.cache`): a cached kernel reads
a bundle's fields by position.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import failures
from .controllers.kernels import rebuild_model, single_input_gain, state_feedback
from .errors import SimulationFailure
from .estimation import _push, rels_update
from .failures import DOMAIN, DONE, NUMERICAL_ERRORS, loop_failure, numerical_reason
from .innovations import predict_state
from .plant.aircraft.integrate import loop_step
from .state import Z

__all__ = ["LoopArgs", "LoopLogs", "run_case_compiled", "run_steps"]

# the entries of run_steps's counts
STEP, CLIPS, D_PROJECTIONS, GUARDS, ACTED_D, ACTED_GUARD, DOMAIN_CODE = range(7)

# the loop's checks (msev_cli.failures), compiled from the code that the Python loop runs
_output_failure = njit(failures.output_failure)
_correction_failure = njit(failures.correction_failure)
_bound_correction = njit(failures.bound_correction)


class LoopArgs(NamedTuple):
    """The loop's own arguments of :func:`run_steps`.

    Attributes
    ----------
    e_m, excitation : ndarray, shape (K,)
        The measurement noise and the excitation of each step.
    du_max, max_error : float
        The bounds on |Δu| and on |y| (inf: none).
    """

    e_m: np.ndarray
    excitation: np.ndarray
    du_max: float
    max_error: float


class LoopLogs(NamedTuple):
    """The per-step datasets that :func:`run_steps` writes at each step that completes, each
    named as the case's dataset (allocated NaN, shape (K,) or (K, ·))."""

    y: np.ndarray
    u_dev: np.ndarray
    du: np.ndarray
    tracking_error: np.ndarray
    theta: np.ndarray
    eps: np.ndarray
    gain: np.ndarray
    xhat: np.ndarray


@njit(cache=True)
def run_steps(loop, plant, law, logs, counts):
    """The K steps of the loop of Fig. 1 (compiled), until the end or a failure.

    Parameters
    ----------
    loop : LoopArgs
        The noise and excitation sequences and the bounds.
    plant : msev_cli.plant.aircraft.integrate.PlantArgs
        The arguments of :func:`~msev_cli.plant.aircraft.integrate.loop_step` and the reference.
    law : msev_cli.controllers.kernels.LawArgs
        The estimator's arguments of :func:`~msev_cli.estimation.rels_update` and the law's.
    logs : LoopLogs
        The per-step datasets, written at each step that completes.
    counts : ndarray of int64
        Indexed by :data:`STEP` (the step running), :data:`CLIPS` … :data:`DOMAIN_CODE`.

    Returns
    -------
    k : int
        The step reached.
    why : int
        :data:`~msev_cli.failures.DONE` or the failure (a code of :mod:`msev_cli.failures`).
    """
    est, K = law.estimator, logs.y.size
    for k in range(K):
        counts[STEP] = k
        y_true = plant.x[k, Z] - plant.z_ref[k]
        why = _output_failure(y_true, loop.max_error)
        if why != DONE:
            return k, why
        y = y_true + loop.e_m[k]
        eps = rels_update(est.theta, est.P, est.y_hist, est.u_hist, est.e_hist, y, est.adapt,
                          est.forgetting, est.posterior, est.max_trace, est.reset_trace, est.p0,
                          est.events)  # fmt: skip
        status = rebuild_model(est.theta, law.project_d, law.model_theta, law.phi, law.psi,
                               law.gamma, law.d)  # fmt: skip
        if status:
            denom = single_input_gain(law.phi, law.psi, law.W, law.S, law.U, law.gain)
            guarded = law.guard and not denom > law.denominator_min
            if guarded:
                law.gain[:] = 0.0
            counts[ACTED_D], counts[ACTED_GUARD] = status == 2, guarded
        counts[D_PROJECTIONS] += counts[ACTED_D]
        counts[GUARDS] += counts[ACTED_GUARD]
        du = state_feedback(law.gain, law.xhat) if law.feedback else 0.0
        why = _correction_failure(du)
        if why != DONE:
            return k, why
        du, clipped = _bound_correction(du, loop.du_max)
        counts[CLIPS] += clipped
        v = du + loop.excitation[k]
        code, u_dev = loop_step(k, v, plant.x, plant.u, plant.nominal_u, plant.saturated,
                                plant.params, plant.wind, plant.T, plant.n_sub,
                                plant.remember and v == 0.0, plant.memory, plant.known,
                                plant.failed)  # fmt: skip
        if code:
            counts[DOMAIN_CODE] = code
            return k, DOMAIN
        _push(est.u_hist, u_dev)
        logs.y[k], logs.u_dev[k], logs.du[k], logs.tracking_error[k] = y, u_dev, du, y_true
        logs.eps[k] = eps
        logs.theta[k] = est.theta
        logs.gain[k] = law.gain
        logs.xhat[k] = law.xhat
        law.xhat[:] = predict_state(law.xhat, law.phi, law.psi, law.gamma, y, u_dev)
    return K, DONE


def run_case_compiled(plant, controller, e_m, excitation, du_max, max_error, arr):
    """The loop of :func:`msev_cli.simulate.run_case` over a started plant, in :func:`run_steps`,
    where the plant and the controller both offer their compiled arguments
    (:meth:`~msev_cli.plant.loop.LoopPlant.compiled_args` and
    :meth:`~msev_cli.controllers.base.Controller.compiled_args` not None).

    Parameters
    ----------
    plant : msev_cli.plant.loop.LoopPlant
        Started.
    controller : msev_cli.controllers.base.Controller
    e_m, excitation : ndarray, shape (K,)
    du_max, max_error : float
        The bounds (inf: none).
    arr : dict
        The per-step datasets, allocated NaN, written in place.

    Returns
    -------
    (status, failed_step, reason, clips) or None
        As the Python loop records them (:func:`msev_cli.failures.case_outcome`); None where the
        case cannot run compiled (nothing run).
    """
    plant_args, law_args = plant.compiled_args(), controller.compiled_args()
    if plant_args is None or law_args is None:
        return None
    logs = LoopLogs(*(arr[name] for name in LoopLogs._fields))
    loop = LoopArgs(e_m, excitation, float(du_max), float(max_error))
    counts = np.zeros(7, dtype=np.int64)
    failure = None
    try:
        k, why = run_steps(loop, plant_args, law_args, logs, counts)
    except NUMERICAL_ERRORS as exc:
        failure = SimulationFailure(int(counts[STEP]), numerical_reason(exc))
    else:
        if why == DOMAIN:
            failure = plant.domain_failure(k, int(counts[DOMAIN_CODE]))
        elif why != DONE:
            failure = loop_failure(why, k, plant.output(k), max_error)
    controller.compiled_finish(
        {"d_projections": int(counts[D_PROJECTIONS]), "denominator_guards": int(counts[GUARDS])}
    )
    return (*failures.case_outcome(failure), int(counts[CLIPS]))


# numba's disk cache does not notice edits of the files these kernels inline (msev_cli.cache).
