"""Online identification of the ARMAX model (6)-(7) by pseudolinear regression, eq. (12).

The regressor (11), as corrected in ERRATA, is

    Z(k) = [-y(k-1) ... -y(k-n), u(k-1) ... u(k-n), ê(k-1) ... ê(k-n)]ᵀ

and Θ = [a₁…aₙ, b₁…bₙ, d₁…dₙ]ᵀ holds the coefficients of A, B and D (not γᵢ = dᵢ − aᵢ, which
:func:`msev_cli.innovations.observer_form` derives from them). The unknown innovations e(k−i) are
replaced by the estimator's own residuals ê (Ljung & Söderström 1983, "pseudolinear regression"):

- ``residual="posterior"`` (default): ê(k) = y(k) − Z(k)ᵀΘ̂(k), the a-posteriori residual;
- ``residual="prior"``: ê(k) = ε(k) = y(k) − Z(k)ᵀΘ̂(k−1), the a-priori prediction error.

Order of work at step k (:meth:`PseudoLinearRegression.update` then
:meth:`PseudoLinearRegression.record_input`): measure y(k); ε(k) = y(k) − Z(k)ᵀΘ̂(k−1); update to
Θ̂(k); compute the residual ê(k); the controller computes u(k) from Θ̂(k); u(k) enters the history.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _push(history, value):
    """Shift a history [v(k-1), ..., v(k-n)] by one step and put ``value`` first."""
    history[1:] = history[:-1]  # numpy buffers overlapping slices
    history[0] = value


@dataclass
class EstimatorEvents:
    """Counts of the safeguard events of one estimator (all zero with the paper's defaults)."""

    covariance_resets: int = 0
    trace_clips: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class PseudoLinearRegression:
    """Recursive pseudolinear regression (RELS) for an ARMAX model of order n, eq. (12).

    Parameters
    ----------
    order : int
        ARMAX order n; Θ has 3n entries [a, b, d].
    theta0 : array_like, optional
        Initial estimate Θ̂(−1) (zeros by default).
    p0 : float
        Initial covariance T(−1) = p0·I.
    forgetting : float
        Exponential forgetting factor λ ∈ (0, 1]; λ = 1 is the paper's (12).
    residual : {"posterior", "prior"}
        Which residual stands in for e(k−i) in later regressors.
    max_trace : float, optional
        Safeguard, off by default: when trace T(k) exceeds it, T(k) is rescaled to this trace.
    reset_trace : float, optional
        Safeguard, off by default: when trace T(k) falls below it, T(k) is reset to p0·I.
    """

    order: int
    theta0: np.ndarray | None = None
    p0: float = 1000.0
    forgetting: float = 1.0
    residual: str = "posterior"
    max_trace: float | None = None
    reset_trace: float | None = None
    events: EstimatorEvents = field(default_factory=EstimatorEvents)

    def __post_init__(self):
        n = self.order
        self.theta = np.zeros(3 * n) if self.theta0 is None else np.array(self.theta0, dtype=float)
        if self.theta.shape != (3 * n,):
            raise ValueError(f"theta0 must have length 3n = {3 * n}")
        self.P = self.p0 * np.eye(3 * n)
        self._y = np.zeros(n)  # y(k-1) ... y(k-n)
        self._u = np.zeros(n)  # u(k-1) ... u(k-n)
        self._e = np.zeros(n)  # ê(k-1) ... ê(k-n)

    def regressor(self) -> np.ndarray:
        """Eq. (11), as corrected in ERRATA: the regression vector Z(k) from the stored history."""
        return np.concatenate((-self._y, self._u, self._e))

    def update(self, y: float, adapt: bool = True) -> float:
        """Eq. (12a)-(12d): one RELS step on the new output y(k); returns ε(k).

        With ``adapt=False`` the estimate is held (a fixed-parameter model) and only the
        prediction error and residual are computed, so that the history stays consistent.
        """
        z = self.regressor()
        eps = float(y - z @ self.theta)  # (12b)
        if adapt:
            lam = self.forgetting
            pz = self.P @ z
            denom = lam + z @ pz
            gain = pz / denom  # (12c), with forgetting
            self.theta = self.theta + gain * eps  # (12a)
            self.P = (self.P - np.outer(pz, pz) / denom) / lam  # (12d), with forgetting
            self.P = 0.5 * (self.P + self.P.T)
            self._guard_covariance()
        resid = eps if self.residual == "prior" else float(y - z @ self.theta)
        _push(self._y, y)
        _push(self._e, resid)
        return eps

    def record_input(self, u: float) -> None:
        """Store the input u(k) actually applied, for the regressors of later steps."""
        _push(self._u, u)

    def _guard_covariance(self) -> None:
        trace = float(np.trace(self.P))
        if self.max_trace is not None and trace > self.max_trace:
            self.P *= self.max_trace / trace
            self.events.trace_clips += 1
        if self.reset_trace is not None and trace < self.reset_trace:
            self.P = self.p0 * np.eye(3 * self.order)
            self.events.covariance_resets += 1


def estimate(y, u, order, **options):
    """Run :class:`PseudoLinearRegression` offline over recorded arrays.

    Parameters
    ----------
    y, u : array_like, shape (K,)
        Output and input records; u[k] is the input applied at step k (after y[k] was measured).
    order : int
        ARMAX order n.
    **options
        Passed to :class:`PseudoLinearRegression` (``theta0``, ``p0``, ``forgetting``, ...).

    Returns
    -------
    theta : ndarray, shape (K, 3n)
        Θ̂(k) after the update at each step k.
    eps : ndarray, shape (K,)
        The a-priori errors ε(k).
    """
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    est = PseudoLinearRegression(order, **options)
    theta = np.empty((len(y), 3 * order))
    eps = np.empty(len(y))
    for k in range(len(y)):
        eps[k] = est.update(y[k])
        theta[k] = est.theta
        est.record_input(u[k])
    return theta, eps
