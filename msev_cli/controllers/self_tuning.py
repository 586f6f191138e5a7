"""The self-tuning structure shared by the model-based laws: estimator, predictor, state feedback.

At every step k (Fig. 1): the pseudolinear regression of eq. (12) updates Θ̂ (unless the case
holds its model); eqs. (5) and (8) give the observer canonical form (Φ̂, Ψ̂, Γ̂) of Θ̂, with D̂
projected onto the stable polynomials first; the law computes its gain for that model; the
correction is Δu(k) = gain · s(k); after the input is applied the predictor advances x̂ with y(k)
and u(k). The state s(k) the gain acts on is set by ``controller.state_estimate``, the same for
every model-based case of a run:

- ``predicted`` (the paper's, eq. 3a): s(k) = x̂(k) = E{x(k) | Y(k−1)}; the law does not use y(k);
- ``current``: s(k) = z(k) = Φ̂x̂(k) + Γ̂ε(k), ε(k) = y(k) − Hx̂(k), so that
  E{x(k+1) | Y(k)} = z(k) + Ψ̂u(k): the law uses y(k) through the innovation, the information
  pattern of the standard MV, GMV and LQG laws (../shared/reference/baselines.md, §1).

With ``model.integral: constant`` the model has a constant load c, A y = B u + D e + c, estimated
as the last entry of Θ̂ (:mod:`msev_cli.estimation`); every law then regulates to the model's
equilibrium with y = 0, Δu(k) = u_ss + gain · (s(k) − s_ss)
(:func:`~msev_cli.innovations.steady_state_into`), which removes a constant offset (docs/model.md,
integral action). ĉ is logged as the dataset ``constant``, Θ̂ = [a, b, d] as ``theta``.

A law subclasses :class:`SelfTuningController` and implements :meth:`~SelfTuningController.gain`.
The model and the gain are rebuilt only when Θ̂ changes, so that a case that holds its model
builds them once.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from ..validators import (
    as_bool,
    as_choice,
    as_float,
    as_float_list,
    as_mapping,
    did_you_mean,
    is_number,
)
from .base import Controller, Dataset, Tuning

__all__ = [
    "COST_TUNING",
    "DATASETS",
    "ESTIMATOR_OVERRIDES",
    "ESTIMATOR_SEARCH",
    "ESTIMATOR_TUNING",
    "INTEGRAL",
    "STATE_ESTIMATES",
    "SelfTuningController",
    "estimator_options",
    "estimator_space",
    "joint_weight",
    "tunes_estimator",
    "validate_cost",
    "validate_estimation",
]

#: The states a self-tuning law can act on (``controller.state_estimate``).
STATE_ESTIMATES = ("predicted", "current")

#: What every self-tuning case logs per case.
DATASETS = (
    Dataset("eps", ("K",), "output"),
    Dataset("theta", ("K", "3n"), "1"),
    Dataset("gain", ("K", "n")),
    Dataset("xhat", ("K", "n")),
    Dataset("time_constant", ("K",), "s", per_step=False),
    Dataset("closed_loop_radius", ("K",), "1", per_step=False),
    Dataset("b_zero_radius", ("K",), "1", per_step=False),
)

#: ``model.integral``: the paper's ARMAX model, or one with a constant load c estimated in the
#: regressor (docs/model.md, integral action).
INTEGRAL = ("none", "constant")

#: What a case with the constant load logs besides :data:`DATASETS`: ĉ(k).
CONSTANT = Dataset("constant", ("K",), "output")

#: The keys of the ``model`` section that configure the estimator of eq. (12).
ESTIMATOR_KEYS = ("p0", "forgetting", "residual", "max_trace", "reset_trace")

#: The estimator's tracking options that ``controller.estimator`` may set per case (null: the
#: ``model`` section's, the same for every case).
ESTIMATOR_OVERRIDES = ("forgetting", "max_trace", "reset_trace")


def estimator_options(model, controller=None):
    """The :class:`~msev_cli.estimation.PseudoLinearRegression` options of a validated ``model``
    section, with the values that the case's validated ``controller`` section (its
    ``case_overrides`` applied) sets in ``controller.estimator`` instead (null: the model's)."""
    options = {key: model.get(key) for key in ESTIMATOR_KEYS}
    per_case = (controller or {}).get("estimator") or {}
    options.update({key: value for key, value in per_case.items() if value is not None})
    options["constant"] = model.get("integral", "none") == "constant"
    return options


#: The estimator's tracking options that ``msev tune --estimator`` can search for a case that
#: identifies its model online (:func:`tunes_estimator`): option -> ``(search parameter, (scale,
#: low, high))``, in the order searched. The trace ranges are in the units of the covariance T
#: of eq. (12), which differ by plant, so they are wide: on the Aerosonde (p0 = 0.1, n = 4)
#: tr T falls from 1.2 to 0.4 with λ = 1 and, with λ = 0.98, winds up to 2.5e6 (median 4e4 over
#: the run: the input excites the b̂ directions little); on ``plant=armax`` (p0 = 1000, n = 4) it
#: falls from 1.2e4 to 0.2 with λ = 1 and to about 4 with λ = 0.98 (docs/tuning.md).
#:
#: - ``forgetting``: 1 − λ log-uniform in [1e-4, 5e-2], memories of 10⁴ to 20 samples;
#: - ``max_trace``: the bound on tr T, log-uniform in [1e-2, 1e6];
#: - ``reset_trace``: the trace below which T is reset to p0·I, log-uniform in [1e-4, 1e2].
#:
#: The untuned values of the options off (λ = 1, no bound, no reset) are outside the ranges and
#: clipped into them (1e-4, 1e6 and 1e-4): off in effect on both plants.
ESTIMATOR_SEARCH = {
    "forgetting": ("forgetting_gap", ("log", 1e-4, 5e-2)),
    "max_trace": ("max_trace", ("log", 1e-2, 1e6)),
    "reset_trace": ("reset_trace", ("log", 1e-4, 1e2)),
}


def _estimator_tuning_overrides(params):
    gap = params.get("forgetting_gap")
    est = {} if gap is None else {"forgetting": 1.0 - float(gap)}
    est.update({key: float(params[key]) for key in ("max_trace", "reset_trace") if key in params})
    return {"estimator": est} if est else {}


def _estimator_tuning_defaults(settings):
    est = settings.get("estimator") or {}

    def value(key, off):
        return off if est.get(key) is None else float(est[key])

    return {
        "forgetting_gap": 1.0 - value("forgetting", 1.0),
        "max_trace": value("max_trace", math.inf),
        "reset_trace": value("reset_trace", 0.0),
    }


#: The estimator's part of the tuning space of a case that identifies its model online, searched
#: on request (``msev tune --estimator``; :data:`ESTIMATOR_SEARCH`): its search values map to the
#: case's ``controller.case_overrides.<case>.estimator`` (those not searched left out: the
#: model's). Its ``defaults`` read ``settings["estimator"]`` as the case runs it, null for off.
ESTIMATOR_TUNING = Tuning(
    space=dict(ESTIMATOR_SEARCH.values()),
    overrides=_estimator_tuning_overrides,
    defaults=_estimator_tuning_defaults,
)


def tunes_estimator(law, case):
    """Whether ``msev tune --estimator`` can search the estimator of ``case`` (a
    :class:`~msev_cli.controllers.base.Case` of ``law``): the case identifies its model online
    (``Case.adapts``), is tunable, and its law takes ``controller.estimator``."""
    return case.adapts and case.tunable and "estimator" in law.keys


def estimator_space(options):
    """The part of the search space that ``msev tune --estimator`` adds for the estimator
    ``options`` (names of :data:`ESTIMATOR_SEARCH`, any order): search parameter -> ``(scale,
    low, high)``, in the order of :data:`ESTIMATOR_SEARCH`; ConfigError (key ``estimator``)
    for an unknown option or none."""
    known = ", ".join(ESTIMATOR_SEARCH)
    if not options:
        raise ConfigError("estimator", "", f"name one or more of the options {known}")
    for name in options:
        if name not in ESTIMATOR_SEARCH:
            hint = did_you_mean(name, ESTIMATOR_SEARCH)
            raise ConfigError("estimator", name, f"is not an estimator option that msev tune "
                              f"searches ({known}){'; ' + hint if hint else ''}")  # fmt: skip
    return dict(ESTIMATOR_SEARCH[k] for k in ESTIMATOR_SEARCH if k in options)


def validate_estimator(section):
    """``controller.estimator``: the estimator's tracking options for the cases that see this
    section (with ``case_overrides.<case>.estimator``, one case): ``forgetting`` in (0, 1],
    ``max_trace`` and ``reset_trace`` > 0, each null (the default) for the ``model`` section's
    value."""
    where = "controller.estimator"
    est = as_mapping(where, section.get("estimator") or {})
    for key in est:
        if key not in ESTIMATOR_OVERRIDES:
            raise ConfigError(f"{where}.{key}", est[key],
                              f"unknown key (keys: {', '.join(ESTIMATOR_OVERRIDES)})")  # fmt: skip
    out = dict.fromkeys(ESTIMATOR_OVERRIDES)
    forgetting = est.get("forgetting")
    if forgetting is not None:
        out["forgetting"] = as_float(f"{where}.forgetting", forgetting, low=0.0, high=1.0,
                                     low_open=True)  # fmt: skip
    for key in ("max_trace", "reset_trace"):
        if est.get(key) is not None:
            out[key] = as_float(f"{where}.{key}", est[key], low=0.0, low_open=True)
    return out


def _weight(key, value, n, pattern):
    """A weight given as a scalar (the paper's pattern) or an explicit list of length n.

    ``pattern="diag-first"`` gives W = [w, 0, ..., 0] (eq. 32); ``pattern="ones"`` gives
    S = s·[1, ..., 1] (eq. 33).
    """
    if is_number(value):
        v = as_float(key, value)
        return [v] + [0.0] * (n - 1) if pattern == "diag-first" else [v] * n
    return as_float_list(key, value, length=n)


def validate_cost(section, order):
    """The weights of the stage cost (2b), from the ``controller`` section.

    Returns ``W`` (the diagonal, length n; a scalar w means diag{w, 0, …, 0}, eq. 32), ``S``
    (length n; a scalar s means s·[1, …, 1]ᵀ, eq. 33) and ``U`` > 0.
    """
    W = _weight("controller.W", section.get("W"), order, "diag-first")
    if min(W) < 0:
        raise ConfigError("controller.W", W, "must be non-negative (W >= 0)")
    return {
        "W": W,
        "S": _weight("controller.S", section.get("S"), order, "ones"),
        "U": as_float("controller.U", section.get("U"), low=0.0, low_open=True),
    }


def _cost_overrides(params):
    w = float(params["w"])
    return {"W": w, "U": 1.0, "S": float(params["c"]) * math.sqrt(w)}


def _cost_defaults(settings):
    W, U, s = settings["W"][0], settings["U"], settings["S"][0]
    return {"w": W / U, "c": s / math.sqrt(W * U) if W * U > 0 else 0.0}


def joint_weight(W, S, U):
    """The joint weight [[W, S], [Sᵀ, U]] of (x(k+1), u(k)) in the stage cost (2b), (n+1, n+1),
    from ``W`` (the diagonal, length n), ``S`` (length n) and ``U``."""
    W, S = np.asarray(W, dtype=float), np.asarray(S, dtype=float)
    n = len(W)
    out = np.zeros((n + 1, n + 1))
    out[:n, :n] = np.diag(W)
    out[:n, n] = out[n, :n] = S
    out[n, n] = float(U)
    return out


def _cost_records(settings):
    """What a trial of MSEV or LQG records: ``min_eig``, the smallest eigenvalue of the joint
    weight (:func:`joint_weight`); negative where the stage cost is indefinite (docs/tuning.md)."""
    weight = joint_weight(settings["W"], settings["S"], settings["U"])
    return {"min_eig": float(np.linalg.eigvalsh(weight)[0])}


#: How ``msev tune`` searches the weights of the stage cost (2b), for the laws that take them
#: (MSEV, LQG). Their gains are invariant under (W, S, U) -> α(W, S, U), so the search fixes
#: U = 1 and searches no redundant scale: W = diag{w, 0, …, 0} with w = W/U log-uniform in
#: [1e-8, 1e2] (the range of W/U that the earlier search, w in [1e-4, 10] and U in [0.1, 1e4],
#: covered), and S = s·[1, …, 1] with s = c·√(w·U), c uniform in [−1, 1] (the cross weight
#: relative to the other two, so that its range does not depend on the plant's units). A preset's
#: (W, S, U) is the point (W/U, S/√(W·U)) of the space.
COST_TUNING = Tuning(
    space={"w": ("log", 1e-8, 1e2), "c": ("linear", -1.0, 1.0)},
    overrides=_cost_overrides,
    defaults=_cost_defaults,
    records=_cost_records,
)


def validate_estimation(section):
    """The settings every self-tuning law shares: ``project_d`` (project D̂ onto stable
    polynomials, default true), ``state_estimate`` (``predicted``, the default, or ``current``)
    and ``estimator`` (:func:`validate_estimator`)."""
    return {
        "project_d": as_bool("controller.project_d", section.get("project_d", True)),
        "state_estimate": as_choice(
            "controller.state_estimate", section.get("state_estimate", "predicted"),
            STATE_ESTIMATES,
        ),
        "estimator": validate_estimator(section),
    }  # fmt: skip


class SelfTuningController(Controller):
    """A state-feedback law on the ARMAX model of order n identified online by eq. (12).

    A registered law names its compiled step (:attr:`law_code`, a law of
    :func:`msev_cli.controllers.kernels.law_control`): its state is then one
    :class:`~msev_cli.controllers.kernels.LawArgs` bundle, which :meth:`control` and
    :meth:`commit` step with the compiled kernels and which the compiled loop steps itself
    (:meth:`compiled_args`), so that both loops give the same bits. A law without one (a
    contributor's, ``law_code`` None) implements :meth:`gain` in Python and runs in the Python
    loop.

    Parameters
    ----------
    name : str
        Case name for the log.
    order : int
        ARMAX order n.
    theta0 : array_like, optional
        Initial (or, with ``adapt=False``, fixed) parameter vector [a, b, d].
    adapt : bool
        Update Θ̂ with eq. (12); ``False`` holds ``theta0``.
    feedback : bool
        Apply Δu = gain · x̂; ``False`` gives the open loop (the estimator still runs).
    project_d : bool
        Project D̂ onto stable polynomials before the predictor uses it (counted as
        ``d_projections``).
    state_estimate : {"predicted", "current"}
        The state the gain acts on: x̂(k) (eq. 3a) or z(k) = Φ̂x̂(k) + Γ̂ε(k) (see the module).
    **estimator
        ``p0``, ``forgetting``, ``residual``, ``max_trace``, ``reset_trace`` and ``constant``
        (the constant load c, ``model.integral: constant``) for
        :class:`~msev_cli.estimation.PseudoLinearRegression`.
    """

    datasets = DATASETS
    #: The name of the law's code in :mod:`msev_cli.controllers.kernels` (``"MSEV"``, ``"LQG"``,
    #: ``"GMV"``; None: no compiled step).
    law_code = None
    #: The law's own safeguards, counted in the log as ``events_<name>``: for a compiled law,
    #: in the order of ``LawArgs.flags[1:]``.
    law_events = ()

    def __init__(self, name, order, theta0=None, adapt=True, feedback=True, project_d=True,
                 state_estimate="predicted", **estimator):  # fmt: skip
        self.name = name
        self.order = int(order)
        self.adapt, self.feedback, self.project_d = adapt, feedback, project_d
        self.current = state_estimate == "current"
        # the compiled kernels are loaded when a controller is built, not when a configuration
        # is validated
        from .. import innovations
        from ..estimation import PseudoLinearRegression
        from . import kernels

        self._innovations = innovations
        self.estimator = PseudoLinearRegression(self.order, theta0=theta0, **estimator)
        self.constant = self.estimator.constant
        self._kernels = kernels
        n = self.order
        if self.constant:  # ĉ is logged apart from Θ̂ = [a, b, d]
            self.datasets = (*self.datasets, CONSTANT)
        # the model (Φ, Ψ, Γ) of the estimate it was built from (none yet: NaN), rebuilt in place
        self._phi, self._psi, self._gamma = np.zeros((n, n)), np.zeros(n), np.zeros(n)
        self._d = np.zeros(n)  # D̂ as projected
        self._model_theta = np.full(self.estimator.theta.size, np.nan)
        self._steady = np.zeros(n + 1)  # the equilibrium with y = 0, [s_ss, u_ss] (constant)
        self._args = None
        if self.law_code is None:
            self.predictor = innovations.StatePredictor(n)
            self._counts = dict.fromkeys(self.compiled_events, 0)
            self._model, self._acted, self._y = None, [], 0.0
            self._diag = {"theta": self.estimator.theta[: 3 * n], "eps": np.nan, "gain": None,
                          "xhat": None}  # fmt: skip

    def _compile(self, **law):
        """Make the law's :class:`~msev_cli.controllers.kernels.LawArgs` (its state from now
        on), with the law's own fields ``law``; a subclass with a :attr:`law_code` calls it at
        the end of its ``__init__``."""
        k = self._kernels
        self._args = k.make_law_args(
            getattr(k, self.law_code), self.order, self.estimator.kernel_args(self.adapt),
            len(self.compiled_events), project_d=self.project_d, feedback=self.feedback,
            current=self.current, model_theta=self._model_theta, phi=self._phi, psi=self._psi,
            gamma=self._gamma, d=self._d, constant=self.constant, steady=self._steady, **law,
        )  # fmt: skip
        self._diag = {"theta": self.estimator.theta[: 3 * self.order], "eps": np.nan,
                      "gain": self._args.gain, "xhat": self._args.state}  # fmt: skip

    def gain(self, phi, psi, gamma):
        """The law's gain for the model (Φ, Ψ, Γ), acting on x̂(k) or, with
        ``state_estimate="current"`` (:attr:`current`), on z(k): ``(gain (n,), flags)``, where
        ``flags`` maps the name of each safeguard the law has to whether it acted (counted in
        the log as ``events_<name>``).

        A law without a compiled step implements it; the loop calls it whenever Θ̂ changes. A
        compiled law's is :func:`~msev_cli.controllers.kernels.law_gain` on a copy of its state
        (nothing of the case changes).
        """
        if self._args is None:
            raise NotImplementedError
        as_array = np.ascontiguousarray
        args = self._args._replace(
            phi=as_array(phi, dtype=float), psi=as_array(psi, dtype=float),
            gamma=as_array(gamma, dtype=float), P=self._args.P.copy(), trial=np.zeros(self.order),
            gain=self._args.gain.copy(), flags=self._args.flags.copy(),
            memo=self._args.memo.copy(),
        )  # fmt: skip
        self._kernels.law_gain(args)
        flags = {name: bool(f) for name, f in zip(self.law_events, args.flags[1:], strict=True)}
        return args.gain, flags

    # --- a law without a compiled step: the same structure, in Python

    def _law(self, theta):
        """Eqs. (5), (8) (with D̂ projected, ``project_d``) and the law's gain for the estimate
        ``theta``, rebuilt only when Θ̂ changes
        (:func:`~msev_cli.controllers.kernels.rebuild_model`): (Φ, Ψ, Γ, gain, flags)."""
        status = self._kernels.rebuild_model(theta, self.project_d, self._model_theta,
                                             self._phi, self._psi, self._gamma, self._d)  # fmt: skip
        if status:
            gain, flags = self.gain(self._phi, self._psi, self._gamma)
            flags = {"d_projections": status == 2, **flags}
            if self.constant:
                found = self._innovations.steady_state_into(
                    self._phi, self._psi, float(theta[-1]), self.current, self._steady
                )
                flags["no_equilibrium"] = not found
            self._model = (self._phi, self._psi, self._gamma, gain, flags)
            self._acted = [event for event, happened in flags.items() if happened]
        return self._model

    def _python_control(self, y):
        eps = self.estimator.update(y, adapt=self.adapt)
        phi, _, gamma, gain, _ = self._law(self.estimator.theta)
        for event in self._acted:  # the safeguards that acted for this model, counted per step
            self._counts[event] = self._counts.get(event, 0) + 1
        xhat = self.predictor.xhat.copy()
        if self.current:  # z(k) = Φx̂(k) + Γ(y(k) − Hx̂(k))
            xhat = phi @ xhat + gamma * (y - xhat[0])
        k = self._kernels
        du = 0.0
        if self.feedback:
            du = (k.regulated_feedback(gain, xhat, self._steady) if self.constant
                  else k.state_feedback(gain, xhat))  # fmt: skip
        self._y, self._diag["eps"], self._diag["gain"], self._diag["xhat"] = y, eps, gain, xhat
        if self.constant:
            self._diag["constant"] = self.estimator.theta[-1]
        return du

    # --- the controller

    def control(self, y):
        if self._args is None:
            return self._python_control(y)
        du = self._kernels.law_control(self._args, float(y))
        self._diag["eps"] = self._args.memo[1]
        if self.constant:
            self._diag["constant"] = self.estimator.theta[-1]
        return du

    def commit(self, u):
        if self._args is None:
            self.estimator.record_input(u)
            self.predictor.advance(self._phi, self._psi, self._gamma, self._y, u)
            if self.constant:  # κ = ĉ·e₁ of the model the step used
                self.predictor.xhat[0] += self._model_theta[-1]
        else:
            self._kernels.law_commit(self._args, float(u))

    def diagnostics(self):
        return self._diag

    def finish(self, arrays, T):
        """The time constant of Â (Fig. 14) and the health of the loop at every step: the
        spectral radius of the frozen-time closed loop that the case flew
        (:func:`~msev_cli.innovations.closed_loop_radius`; not for the open loop, which applies
        no gain) and the largest zero of B̂ (:func:`~msev_cli.innovations.b_zero_radius`)."""
        from ..innovations import b_zero_radius, closed_loop_radius
        from ..time_constants import armax_time_constant

        theta = arrays["theta"]
        out = {"time_constant": armax_time_constant(theta[:, : self.order], T)}
        if self.feedback:
            out["closed_loop_radius"] = closed_loop_radius(theta, arrays["gain"], self.current)
        out["b_zero_radius"] = b_zero_radius(theta)
        return out

    @property
    def compiled_events(self):
        """The names of ``LawArgs.counts``: ``d_projections``, then :attr:`law_events`, then,
        with the constant load, ``no_equilibrium`` (the model has B̂(1) = 0)."""
        return ("d_projections", *self.law_events, *(("no_equilibrium",) if self.constant else ()))

    def events(self):
        counts = self._counts if self._args is None else dict(
            zip(self.compiled_events, (int(c) for c in self._args.counts), strict=True))  # fmt: skip
        return {**counts, **self.estimator.events.as_dict()}

    def compiled_args(self):
        """The law's :class:`~msev_cli.controllers.kernels.LawArgs` (its own state), or None
        for a law without a compiled step."""
        return self._args
