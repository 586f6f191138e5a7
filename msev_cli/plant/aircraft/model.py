"""The configured aircraft: :class:`Aircraft`, a thin Python wrapper over the compiled plant.

Its methods follow the plant's calling convention ``(t, x, u, ...)`` (that of python-control,
``updfcn(t, x, u, params)``, with ``params`` the aircraft itself; see
:mod:`msev_cli.plant.aircraft.integrate`): the time comes first, then the state and the input, then the
optional ``throttle``, ``wind`` and ``T``.

>>> from msev_cli.plant import load
>>> plant = load("aerosonde")
>>> tr = plant.trim(25.0, 100.0)
>>> x1 = plant.step(0.0, tr.x, tr.u * [0, 1, 0], T=0.5)  # one sample, delta_A = delta_R = 0
"""

import math
from dataclasses import dataclass

import numpy as np

from ...cache import check_kernels
from ...errors import SimulationFailure
from ...failures import domain_reason
from ...state import DA, DE, DR, N_INPUTS, N_STATES, PHI, THETA, U, V, W
from . import aerosonde, integrate
from . import config as _config
from .linearize import airframe_jacobians, closed_loop_jacobians, discretize
from .params import SATURATION, THROTTLE_REF, G
from .trim import trim

__all__ = ["Aircraft", "ForcesMoments"]


#: The wind of a step without one (the kernels read their wind, and never write it).
_CALM = np.zeros(3)


def _substeps(T, dt_sub):
    """``ceil(T / dt_sub)``, at least 1, for a checked ``T``."""
    return max(1, math.ceil(float(T) / dt_sub - 1e-9))


@dataclass(frozen=True)
class ForcesMoments:
    """Body-axis forces and moments at one state (see :meth:`Aircraft.forces_moments`).

    Attributes
    ----------
    force : ndarray, shape (3,)
        ``[fx, fy, fz]`` [N], gravity included when requested.
    moment : ndarray, shape (3,)
        ``[l, m, n]`` [N m] (roll, pitch, yaw), propeller torque included when switched on.
    thrust, torque : float
        Propeller thrust [N] and torque [N m].
    """

    force: np.ndarray
    moment: np.ndarray
    thrust: float
    torque: float


class Aircraft:
    """A configured 6-DOF aircraft (``kind: aircraft``).

    Build it with :meth:`from_config` or :func:`msev_cli.plant.load`. The state and input orders
    are those of :mod:`msev_cli.state`.

    Attributes
    ----------
    name : str
        The airframe's name.
    config : dict
        The validated plant section.
    params : ndarray
        The parameter vector passed to the compiled functions.
    saturation : float
        Surface limit [rad].
    dt_sub : float
        Longest RK4 substep [s].
    sample_time : float
        The sampling period ``T`` for which :attr:`n_sub` is given.
    n_sub : int
        Integrator steps per sample of length :attr:`sample_time`, ``ceil(T / dt_sub)``.
    trim_point : TrimResult
        Level trim at ``trim.airspeed`` and ``trim.altitude``.
    """

    kind = "aircraft"

    def __init__(self, config, params, trim_point, sample_time=0.5):
        check_kernels()  # numba's disk cache of the compiled model fresh, once per process
        self.config = config
        self.name = str(config["name"])
        self.params = params
        self.saturation = float(params[SATURATION])
        self.dt_sub = float(config["dt_sub"])
        self.sample_time = float(sample_time)
        self.n_sub = self.n_substeps(sample_time)
        self.trim_point = trim_point

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(cls, section, *, T=0.5):
        """Build from a validated ``plant`` section, which is trusted, not checked again.

        Validate it first with :func:`msev_cli.plant.validate` (the run schema does, once);
        :func:`msev_cli.plant.load` does both.

        Parameters
        ----------
        section : Mapping
            The plant section, as :func:`msev_cli.plant.validate` returns it (with the same
            ``T``); copied as a plain dict.
        T : float
            Sampling period [s] for :attr:`n_sub` (the paper's 0.5 s by default).

        Raises
        ------
        ConfigError
            No steady flight exists at the configured trim (``plant.trim``) or at the
            autothrottle's ``airspeed_ref`` (``plant.thrust``).
        """
        check_kernels()  # before the trim below runs the compiled model
        cfg = _config.to_dict(section)
        params = _config.pack(cfg, throttle_ref=0.5)
        tcfg = cfg["trim"]
        level = trim(params, float(tcfg["airspeed"]), float(tcfg["altitude"]))
        ref = cfg["thrust"]["throttle_ref"]
        if ref is None:
            at = float(cfg["thrust"]["airspeed_ref"])
            ref = (
                level.throttle
                if at == level.airspeed
                else trim(params, at, float(tcfg["altitude"]), key="plant.thrust").throttle
            )
        params[THROTTLE_REF] = ref
        return cls(cfg, params, level, sample_time=T)

    def n_substeps(self, T):
        """Integrator steps for a sample of ``T`` seconds: ``ceil(T / dt_sub)`` (at least 1).

        Raises :class:`~msev_cli.errors.ConfigError` unless ``T > 0`` and ``dt_sub <= T``.
        """
        _config.check_sample_time(T, self.dt_sub)
        return _substeps(T, self.dt_sub)

    @property
    def throttle_ref(self):
        """Reference throttle of the thrust rule (the trim throttle unless configured)."""
        return float(self.params[THROTTLE_REF])

    def __repr__(self):
        return (
            f"Aircraft(name={self.name!r}, thrust={self.config['thrust']['rule']!r}, "
            f"lateral_loop={bool(self.config['lateral']['enabled'])}, "
            f"saturation={self.saturation}, dt_sub={self.dt_sub})"
        )

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _vec(value, n, name):
        if type(value) is np.ndarray and value.shape == (n,) and value.dtype == np.float64:
            return value if value.flags.c_contiguous else value.copy()  # the loop's own arrays
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.shape != (n,):
            raise ValueError(f"{name} must have {n} elements, got shape {np.shape(value)}")
        return np.ascontiguousarray(arr)

    def _wind(self, wind):
        return _CALM if wind is None else self._vec(wind, 3, "wind")

    def _throttle(self, throttle):
        return self.throttle_ref if throttle is None else float(throttle)

    # ------------------------------------------------------------------ bare airframe
    def derivatives(self, t, x, u, throttle=None, wind=None):
        """Eq. (28): ``x' = f(t, x, u)`` of the bare airframe.

        Parameters
        ----------
        t : float
            Time [s] (mass schedule).
        x : array_like, shape (12,)
            State, eq. (29).
        u : array_like, shape (3,)
            Surface deflections actually applied ``[delta_A, delta_E, delta_R]`` [rad]; not
            saturated here. No inner loop and no thrust rule act.
        throttle : float, optional
            Throttle; the reference (trim) throttle by default.
        wind : array_like, shape (3,), optional
            Body-axis air-mass velocity [m/s].

        Returns
        -------
        ndarray, shape (12,)
        """
        x = self._vec(x, N_STATES, "x")
        u = self._vec(u, N_INPUTS, "u")
        out = np.empty(N_STATES)
        integrate.airframe_derivatives(
            float(t), x, u, self.params, self._throttle(throttle), self._wind(wind), out
        )
        return out

    def forces_moments(self, t, x, u, throttle=None, wind=None, gravity=True):
        """Body forces and moments of the bare airframe (the reference "Case 1" quantities).

        Parameters are those of :meth:`derivatives`; with ``gravity=True`` the body-axis weight
        ``m g [-sin(theta), cos(theta) sin(phi), cos(theta) cos(phi)]`` is included in the force,
        as in the published check values.

        Returns
        -------
        ForcesMoments
        """
        x = self._vec(x, N_STATES, "x")
        u = self._vec(u, N_INPUTS, "u")
        fx, fy, fz, l, m, n, thrust, torque = aerosonde.forces_moments(
            x, u[DA], u[DE], u[DR], self.params, self._throttle(throttle), self._wind(wind)
        )
        force = np.array([fx, fy, fz])
        if gravity:
            mass = integrate.mass_properties(float(t), self.params)[0]
            g = self.params[G]
            phi, theta = x[PHI], x[THETA]
            force += (
                mass
                * g
                * np.array(
                    [-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)]
                )
            )
        return ForcesMoments(force, np.array([l, m, n]), float(thrust), float(torque))

    # ------------------------------------------------------------------ with the inner loops
    def applied_inputs(self, x, u_cmd, wind=None):
        """Surfaces and throttle applied for the commands ``u_cmd``: lateral loop, saturation and
        thrust rule as configured. They do not depend on the time: no ``t``.

        Returns
        -------
        u : ndarray, shape (3,)
        throttle : float
        """
        x = self._vec(x, N_STATES, "x")
        u_cmd = self._vec(u_cmd, N_INPUTS, "u_cmd")
        da, de, dr, dt = integrate.applied_inputs(x, u_cmd, self.params, self._wind(wind))
        return np.array([da, de, dr]), float(dt)

    def closed_derivatives(self, t, x, u_cmd, wind=None):
        """``x' = f(t, x, u_cmd)`` with the lateral loop, the saturation and the thrust rule
        closed (:func:`msev_cli.plant.aircraft.integrate.closed_derivatives`).

        Parameters
        ----------
        t : float
            Time [s] (mass schedule).
        x : array_like, shape (12,)
        u_cmd : array_like, shape (3,)
            Commanded ``[delta_A, delta_E, delta_R]`` [rad].
        wind : array_like, shape (3,), optional
            Body-axis air-mass velocity [m/s].

        Returns
        -------
        ndarray, shape (12,)
        """
        x = self._vec(x, N_STATES, "x")
        u_cmd = self._vec(u_cmd, N_INPUTS, "u_cmd")
        out = np.empty(N_STATES)
        integrate.closed_derivatives(float(t), x, u_cmd, self.params, self._wind(wind), out)
        return out

    def step(self, t, x, u_cmd, wind=None, T=None, *, check=True):
        """One sample: :func:`msev_cli.plant.aircraft.integrate.step` with ``n_substeps(T)`` substeps.

        Parameters
        ----------
        t : float
            Time at the start [s].
        x : array_like, shape (12,)
        u_cmd : array_like, shape (3,)
            Commanded ``[delta_A, delta_E, delta_R]``, held over ``T``.
        wind : array_like, shape (3,), optional
            Body-axis air-mass velocity held over ``T``.
        T : float, optional
            Sampling period [s]; :attr:`sample_time` by default.
        check : bool
            Raise :class:`~msev_cli.errors.SimulationFailure` when the new state is outside the
            model's domain (step index ``round(t / T) + 1``).

        Returns
        -------
        ndarray, shape (12,)
        """
        if T is None or T == self.sample_time:  # checked when the aircraft was built
            T, n_sub = self.sample_time, self.n_sub
        else:
            n_sub = self.n_substeps(T)
        x = self._vec(x, N_STATES, "x")
        u_cmd = self._vec(u_cmd, N_INPUTS, "u_cmd")
        x1 = integrate.step(float(t), x, u_cmd, self.params, self._wind(wind), float(T), n_sub)
        if check:
            code = integrate.domain_error(x1, self.params)
            if code:
                raise SimulationFailure(round(t / T) + 1, self.domain_reason(code, x1))
        return x1

    def simulate(self, t0, x0, u_seq, wind_seq=None, T=None):
        """Simulate ``K = len(u_seq)`` samples from ``x0``; returns the states, shape (K+1, 12).

        Parameters
        ----------
        t0 : float
            Time of ``x0`` [s].
        x0 : array_like, shape (12,)
        u_seq : array_like, shape (K, 3)
            Commands held over each sample.
        wind_seq : array_like, shape (K, 3), optional
            Body-axis air-mass velocity held over each sample.
        T : float, optional
            Sampling period [s]; :attr:`sample_time` by default.

        Raises
        ------
        SimulationFailure
            A state left the model's domain; ``step`` is its sample index ``k`` (row of the
            trajectory), ``reason`` says why. The partial trajectory is in its
            ``trajectory`` attribute.
        """
        T = self.sample_time if T is None else T
        x0 = self._vec(x0, N_STATES, "x0")
        u_seq = np.ascontiguousarray(np.asarray(u_seq, dtype=float).reshape(-1, N_INPUTS))
        k = u_seq.shape[0]
        if wind_seq is None:
            wind_seq = np.zeros((k, 3))
        wind_seq = np.ascontiguousarray(np.asarray(wind_seq, dtype=float).reshape(k, 3))
        out = np.empty((k + 1, N_STATES))
        fail, code = integrate.simulate_samples(
            float(t0), x0, u_seq, self.params, wind_seq, float(T), self.n_substeps(T), out
        )
        if fail >= 0:
            err = SimulationFailure(fail, self.domain_reason(code, out[fail]))
            err.trajectory = out
            raise err
        return out

    def domain_error(self, x):
        """0 if ``x`` is inside the model's domain, else a code of ``DOMAIN_REASONS``."""
        return int(integrate.domain_error(self._vec(x, N_STATES, "x"), self.params))

    def domain_reason(self, code, x=None):
        """Human-readable reason for a :func:`domain_error` code, with the configured limits."""
        dom = self.config["domain"]
        base = domain_reason(integrate.DOMAIN_REASONS, code)
        detail = {
            integrate.DOMAIN_AIRSPEED: f" = {dom['min_airspeed']} m/s",
            integrate.DOMAIN_THETA: f" = {dom['max_theta_deg']} deg",
            integrate.DOMAIN_ALPHA: f" = {dom['max_alpha']} rad",
        }.get(int(code), "")
        if x is not None and int(code) == integrate.DOMAIN_AIRSPEED:
            detail += f" (speed = {np.linalg.norm(np.asarray(x)[[U, V, W]]):.3g} m/s)"
        if x is not None and int(code) == integrate.DOMAIN_THETA:
            detail += f" (theta = {math.degrees(float(np.asarray(x)[THETA])):.3g} deg)"
        if x is not None and int(code) == integrate.DOMAIN_ALPHA:
            xa = np.asarray(x)
            detail += f" (alpha = {math.atan2(xa[W], xa[U]):.3g} rad)"
        return base + detail

    # ------------------------------------------------------------------ trim and linear models
    def trim(self, airspeed=None, altitude=None, gamma=0.0, t=0.0, *, method="exact"):
        """Steady wings-level trim of the bare airframe (see :mod:`msev_cli.plant.aircraft.trim`).

        Parameters
        ----------
        airspeed, altitude : float, optional
            [m/s], [m]; default ``trim.airspeed`` and ``trim.altitude`` of the config.
        gamma : float
            Flight-path angle [rad], positive climbing.
        t : float
            Time [s] (mass schedule).
        method : {"exact", "least_squares"}
            ``exact``: a true equilibrium (sideslip free). ``least_squares``: the published
            formulation of Beard & McLain (``v = 0`` imposed, residual minimised).

        Returns
        -------
        TrimResult
            ``x``, ``u`` (3,), ``throttle``, ``alpha``, ``beta``, ``theta``, ``airspeed``, ...
        """
        tcfg = self.config["trim"]
        airspeed = float(tcfg["airspeed"]) if airspeed is None else float(airspeed)
        altitude = float(tcfg["altitude"]) if altitude is None else float(altitude)
        return trim(self.params, airspeed, altitude, float(gamma), float(t), method=method)

    def linearize(
        self, t, x, u, *, throttle=None, wind=None, closed_loop=False, return_throttle=False
    ):
        """``A = df/dx`` (12 x 12) and ``B = df/du`` (12 x 3) at any ``(t, x, u)``.

        Parameters
        ----------
        t : float
            Time [s] (mass schedule).
        x : array_like, shape (12,)
        u : array_like, shape (3,)
            Bare airframe: the applied surfaces. Closed loop: the commands ``u_cmd``.
        throttle : float, optional
            Bare airframe only: the throttle (the reference throttle by default).
        wind : array_like, shape (3,), optional
        closed_loop : bool
            ``False``: the bare airframe, throttle held (exact complex-step Jacobians).
            ``True``: the lateral loop, the saturation and the thrust rule closed, as
            :meth:`step` integrates them (the model Fig. 14 linearises).
        return_throttle : bool
            Bare airframe only: also return ``df/d(throttle)`` (12,).

        Returns
        -------
        A, B : ndarray
        b_throttle : ndarray, shape (12,)
            Only with ``return_throttle=True``.
        """
        x = self._vec(x, N_STATES, "x")
        u = self._vec(u, N_INPUTS, "u")
        if closed_loop:
            if return_throttle:
                raise ValueError("return_throttle applies to the bare airframe only")
            return closed_loop_jacobians(float(t), x, u, self.params, self._wind(wind))
        A, B, b_t = airframe_jacobians(
            float(t), x, u, self.params, self._throttle(throttle), self._wind(wind)
        )
        return (A, B, b_t) if return_throttle else (A, B)

    @staticmethod
    def discretize(A, B, T):
        """Exact zero-order-hold discretisation (see :func:`msev_cli.plant.flight.discretize`)."""
        return discretize(A, B, T)
