"""The result of the nominal search of eq. (31), and its feasibility checks (the infeasibility
rule, applied to a computed result and to one loaded from the cache alike)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .. import state as _st
from ..errors import SimulationFailure

__all__ = [
    "NominalResult",
    "check_feasibility",
    "domain_left",
    "infeasible_runs",
    "nominal_failure",
]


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
        ``"bounded"``, ``"secant"`` or ``"nelder-mead"``.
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

    def groups(self, input_units):
        """The datasets of the log's ``/nominal`` group (path -> array or (array, units)); the
        inputs in ``input_units`` (the plant's)."""
        return {
            "nominal/x": (self.x, "SI (state order of eq. 29)"),
            "nominal/u": (self.u, input_units),
            "nominal/z_desired": (self.z_desired, "m"),
            "nominal/deflection": (self.deflection, "m"),
            "nominal/evaluations": self.evaluations,
            "nominal/domain_limited": np.asarray(self.domain_limited, dtype=np.float64),
        }

    def raise_if_failed(self):
        """Raise the :func:`nominal_failure` of a ``"failed"`` result (at its failure step)."""
        if self.status == "failed":
            raise nominal_failure(self.failure_step or 0, self.failure)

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


def nominal_failure(step, text):
    """The :class:`~msev_cli.errors.SimulationFailure` that stops a run on its nominal control:
    ``"nominal control: <text>"`` at sample ``step``."""
    return SimulationFailure(step, f"nominal control: {text}")


def domain_left(state, domain, reason, k=None, T=None, de=None):
    """The ``failure`` of a search whose nominal state left the plant's domain, for
    :func:`finished_result`.

    Parameters
    ----------
    state : str
        What left, for example ``"the nominal state"``.
    domain : str
        The domain, for example ``"plant.domain"``.
    reason : str
        The plant's reason for its domain code.
    k : int, optional
        The sample whose step left; None: ``state`` (the trimmed start) is outside already.
    T : float, optional
        Sampling period (s), with ``k``.
    de : str, optional
        The sample's δE, formatted with its units, with ``k``.

    Returns
    -------
    str
    """
    if k is None:
        return f"{state} is outside {domain}: {reason}"
    return (f"{state} left {domain} during sample k = {k} (t = {k * T:.1f}–{(k + 1) * T:.1f} s) "
            f"with δE = {de}: {reason}")  # fmt: skip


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


def finished_result(x, u, evaluations, domain_limited, trajectory, T, horizon, method, bounds,
                    failed_step=-1, at_start=False, failure=None):  # fmt: skip
    """The :class:`NominalResult` of a finished search of eq. (31), on any plant.

    ``x`` (K+1, 12) and ``u`` (K, 3) are the states and inputs found, NaN where none was. When
    the nominal left the plant's domain (``failed_step`` ≥ 0, explained by ``failure``), the
    result is ``"failed"``: with ``at_start`` (the trimmed start itself is outside) every state
    but the first and every input become NaN, otherwise the inputs after the failing sample. The
    desired Z and the deflection follow from the states (``trajectory.z_nom_state``).
    """
    failed = failed_step >= 0
    if failed and at_start:
        x[1:] = np.nan
        u[:] = np.nan
    elif failed:
        u[failed_step + 1 :, :] = np.nan
    z_des = trajectory.z_nom_state(x, np.arange(len(x)) * T)
    z_des = np.where(np.isfinite(x[:, _st.Z]), z_des, np.nan)
    return NominalResult(
        x=x, u=u, z_desired=z_des, deflection=x[:, _st.Z] - z_des, evaluations=evaluations,
        domain_limited=domain_limited, horizon=horizon, method=method, bounds=tuple(bounds), T=T,
        status="failed" if failed else "ok", warnings=[failure] if failed else [],
        failure=failure if failed else None, failure_step=int(failed_step) if failed else None,
    )  # fmt: skip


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
        result.raise_if_failed()
        if found:
            raise nominal_failure(found[0][0], found[0][1])
    for msg in result.warnings:
        warnings.warn(f"nominal control: {msg}", RuntimeWarning, stacklevel=3)
    return result
