"""Certainty-equivalence LQG: the infinite-horizon sum of the stage cost (2b), cases ``lqg`` and
``lqg_fixed``.

The introduction of the paper sets MSEV against the adaptive LQG controller, its analogue "at a
much lower computational cost, at the cost of some performance loss". With the same weights W, S
and U, the LQG law minimises Σₖ E{x(k+1)ᵀWx(k+1) + 2x(k+1)ᵀSu(k) + u(k)ᵀUu(k)} instead of its
first term alone (../shared/reference/baselines.md, §1; Åström & Wittenmark, *Computer-Controlled
Systems*, ch. 11):

- acting on x̂(k) (``state_estimate: predicted``): with (Q, N, R) of
  :func:`~msev_cli.controllers.self_tuning.stage_cost`, P solves the discrete algebraic Riccati
  equation of (Φ, Ψ, Q, R, N) and u = −(R + ΨᵀPΨ)⁻¹(ΨᵀPΦ + Nᵀ)x̂(k). From P = 0 its first step
  is the MSEV gain (3b).
- acting on z(k) = Φx̂(k) + Γε(k) (``current``): x(k+1) = z(k) + Ψu(k) is known given Y(k), so the
  stage cost is zᵀWz + 2zᵀ(WΨ + S)u + uᵀRu with z(k+1) = Φz(k) + ΦΨu(k) + Γe(k+1): the Riccati
  equation of (Φ, ΦΨ, W, R, WΨ + S). From P = 0 its first step is the MSEV gain on z(k).

The gain is recomputed whenever Θ̂ changes (``scipy.linalg.solve_discrete_are``). Where the
equation has no stabilising solution for an estimate (SciPy fails, or the closed loop
Φ − ΨK has a pole on or outside the unit circle), the law keeps its last gain (zero at the
start) and counts the event as ``riccati_failures``.
"""

from __future__ import annotations

import numpy as np

from .base import Case, Law
from .self_tuning import (
    COST_TUNING,
    SelfTuningController,
    estimator_options,
    stage_cost,
    validate_cost,
    validate_estimation,
)

__all__ = ["LAW", "LQGController", "lqg_gain", "riccati_iterations"]


def riccati_iterations(A, B, Q, R, N, iterations):
    """``iterations`` steps of the Riccati recursion from P = 0, and the gain of the last:
    P ← AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ) + Q, K = (R + BᵀPB)⁻¹(BᵀPA + Nᵀ) with the P
    before the step. One step gives the one-step (MSEV) gain R⁻¹Nᵀ; many converge to the DARE."""
    P = np.zeros_like(Q)
    for _ in range(int(iterations)):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + N.T)
        P = A.T @ P @ A - (A.T @ P @ B + N) @ K + Q
    return K


def lqg_gain(phi, psi, W, S, U, current=False, iterations=None):
    """The certainty-equivalence LQG gain for the stage cost (2b) and the model (Φ, Ψ).

    Parameters
    ----------
    phi : array_like (n, n)
    psi : array_like (n,)
    W : array_like (n, n)
    S : array_like (n,)
    U : float
    current : bool
        The gain acts on z(k) = Φx̂(k) + Γε(k) instead of x̂(k).
    iterations : int, optional
        Instead of the DARE, this many steps of the Riccati recursion from P = 0
        (:func:`riccati_iterations`; one step is the MSEV gain).

    Returns
    -------
    gain : ndarray (n,) or None
        u = gain · x̂(k) (or · z(k)); None when the Riccati equation has no stabilising solution.
    """
    from scipy.linalg import solve_discrete_are

    phi, psi = np.asarray(phi, dtype=float), np.asarray(psi, dtype=float)
    Q, N, R = stage_cost(phi, psi, W, S, U)
    A, B = phi, psi.reshape(-1, 1)
    if current:
        B = phi @ B
        Q, N = W, W @ psi.reshape(-1, 1) + np.asarray(S, dtype=float).reshape(-1, 1)
    if iterations is not None:
        return -riccati_iterations(A, B, Q, R, N, iterations)[0]
    try:
        with np.errstate(all="ignore"):
            P = solve_discrete_are(A, B, Q, R, s=N)
            K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + N.T)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(K)) or np.max(np.abs(np.linalg.eigvals(A - B @ K))) >= 1.0:
        return None
    return -K[0]


class LQGController(SelfTuningController):
    """The self-tuning certainty-equivalence LQG controller (see the module).

    Parameters
    ----------
    name, order, theta0, adapt, feedback, project_d, state_estimate, **estimator
        As :class:`~msev_cli.controllers.self_tuning.SelfTuningController`.
    W, S, U
        The weights of eq. (2b), as for MSEV.
    """

    def __init__(self, name, order, W, S, U, **options):
        super().__init__(name, order, **options)
        self._W, self._S = np.diag(np.asarray(W, dtype=float)), np.asarray(S, dtype=float)
        self._U = float(U)
        self._previous = np.zeros(self.order)

    def gain(self, phi, psi, gamma):
        gain = lqg_gain(phi, psi, self._W, self._S, self._U, current=self.current)
        failed = gain is None
        if failed:
            gain = self._previous
        self._previous = gain
        return gain, {"riccati_failures": failed}


def _build(case, config, theta_prior):
    model, ctrl = config["model"], config["controller"]
    return LQGController(
        case.name,
        model["order"],
        ctrl["W"],
        ctrl["S"],
        ctrl["U"],
        theta0=theta_prior if theta_prior is not None else model.get("theta0"),
        project_d=ctrl["project_d"],
        state_estimate=ctrl["state_estimate"],
        **case.options,
        **estimator_options(model),
    )


def _validate(section, order):
    return {**validate_cost(section, order), **validate_estimation(section)}


LAW = Law(
    name="lqg",
    keys=("W", "S", "U", "project_d", "state_estimate"),
    validate=_validate,
    cases=(
        Case("lqg", True, {"adapt": True}, "certainty-equivalence LQG on the identified model"),
        Case("lqg_fixed", False, {"adapt": False}, "LQG on the prior model, held constant"),
    ),
    build=_build,
    controller=LQGController,
    tuning=COST_TUNING,
)
