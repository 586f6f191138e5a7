"""The gust generator: body-axis gusts [u_g, v_g, w_g] from the exactly sampled forming filters.

:func:`make_turbulence` builds a :class:`Turbulence` from a ``disturbance`` section as returned by
:func:`~msev_cli.disturbances.settings.validate`; :meth:`Turbulence.step` gives one gust per sample
interval, re-discretising the filters (:mod:`~msev_cli.disturbances.filters`,
:mod:`~msev_cli.disturbances.discretization`) when the airspeed or the altitude moves to another
point of their grids, and keeping the filter state.

Randomness comes only from the ``numpy.random.Generator`` passed in: the first step draws the
initial state from the stationary distribution (one standard normal per filter state), every step
then one standard normal per filter state.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..errors import SimulationFailure
from .discretization import discretize, psd_factor, stationary_covariance
from .filters import MIL_INTENSITY, PAPER_INTENSITY, dryden_abc, paper_abc, von_karman_abc
from .settings import AXES
from .spectra import LOW_ALTITUDE_RANGE

__all__ = ["Turbulence", "make_turbulence"]

# The filters are evaluated at the airspeed and altitude rounded to these grids (m/s, m), which key
# the discretisation cache: 0.2 % of the airspeed and 0.5 % of the altitude at 25 m/s and 100 m.
_V_PER = 20.0  # 1/0.05 m/s
_H_PER = 2.0  # 1/0.5 m
_CACHE_SIZE = 4096


class Turbulence:
    """Body-axis gust generator, one exact discrete step per sample interval.

    Parameters
    ----------
    filters : callable
        ``filters(airspeed, altitude) -> ((A, B, C) of u, of v, of w)``, continuous single-input
        single-output forming filters without feedthrough, in state coordinates that keep their
        meaning when the airspeed or the altitude changes.
    T : float
        Sampling period, s.
    rng : numpy.random.Generator
        The only source of randomness. The initial state is drawn from the stationary distribution at
        the first call, then each step draws one standard normal per filter state.
    intensity : float
        Two-sided intensity of the driving white noise (π for the MIL models, 1 for eq. (35)).
    axes : sequence of {"u", "v", "w"}
        Components to generate; the others are zero.
    uses_airspeed, uses_altitude : bool
        Whether ``filters`` depends on them (decides the discretisation cache key).
    altitude_range : (float, float), optional
        Altitudes (m) where ``filters`` is valid. Below, the altitude is clamped; above, it is
        clamped (with one note in :attr:`notes`) or :class:`~msev_cli.errors.SimulationFailure` is raised,
        according to ``high_altitude``.
    high_altitude : {"clamp", "raise"}
    """

    def __init__(
        self,
        filters: Callable,
        T: float,
        rng: np.random.Generator,
        *,
        intensity: float,
        axes: Sequence[str] = AXES,
        uses_airspeed: bool = True,
        uses_altitude: bool = True,
        altitude_range: tuple | None = None,
        high_altitude: str = "clamp",
    ):
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        if not (math.isfinite(T) and T > 0):
            raise ValueError(f"T must be finite and > 0, got {T!r}")
        self.filters, self.T, self.intensity = filters, float(T), float(intensity)
        self.axes = tuple(a for a in AXES if a in set(axes))
        self.uses_airspeed, self.uses_altitude = uses_airspeed, uses_altitude
        self.altitude_range, self.high_altitude = altitude_range, high_altitude
        self._rng = rng
        self._x = None  # filter states of the active axes, stacked
        self._k = 0  # samples generated so far
        self._cache: dict = {}
        self._warned = False
        #: notes on the model's range (an altitude above the low-altitude model, say), once each
        self.notes: list = []

    @property
    def state(self):
        """Copy of the stacked filter state (None before the first step)."""
        return None if self._x is None else self._x.copy()

    def _inputs(self, airspeed, altitude):
        """Checked (V, h) as used by the filters, and the cache key."""
        V, h = float(airspeed), float(altitude)
        if self.uses_airspeed and not (math.isfinite(V) and V > 0):
            raise SimulationFailure(self._k, f"turbulence: airspeed {V!r} m/s is not finite > 0")
        if self.uses_altitude:
            if not math.isfinite(h):
                raise SimulationFailure(self._k, f"turbulence: altitude {h!r} m is not finite")
            lo, hi = self.altitude_range if self.altitude_range else (-math.inf, math.inf)
            if h > hi:
                if self.high_altitude == "raise":
                    raise SimulationFailure(
                        self._k,
                        f"turbulence: altitude {h:.1f} m is above the low-altitude model "
                        f"({hi:.1f} m = 1000 ft); set disturbance.high_altitude=clamp to hold it",
                    )
                if not self._warned:
                    self.notes.append(
                        f"turbulence: altitude {h:.1f} m above {hi:.1f} m (1000 ft) from step "
                        f"{self._k} on; using the 1000 ft scales and intensities "
                        "(disturbance.high_altitude=clamp)"
                    )
                    self._warned = True
            h = min(max(round(h * _H_PER) / _H_PER, lo), hi)
        return (round(V * _V_PER) / _V_PER if self.uses_airspeed else None), (
            h if self.uses_altitude else None
        )

    def _discrete(self, V, h):
        """Block-diagonal (A_d, G, C) of the active axes at (V, h), C with rows u, v, w; cached."""
        hit = self._cache.get((V, h))
        if hit is not None:
            return hit
        active = [(i, abc) for i, abc in enumerate(self.filters(V, h)) if AXES[i] in self.axes]
        n = sum(abc[0].shape[0] for _, abc in active)
        Ad, G, C = np.zeros((n, n)), np.zeros((n, n)), np.zeros((3, n))
        P = np.zeros((n, n)) if self._x is None else None
        j, done = 0, {}
        for i, abc in active:
            A, B, Ci = abc
            m = A.shape[0]
            blk = slice(j, j + m)
            if id(abc) not in done:  # eq. (35) uses one filter on all three axes
                Adi, Gi, _, _ = discretize(A, B, Ci, np.zeros((1, 1)), self.T, self.intensity)
                Pi = None
                if P is not None:
                    Pi = stationary_covariance(A, B, self.intensity)
                done[id(abc)] = Adi, Gi, Pi
            Ad[blk, blk], G[blk, blk], Pi = done[id(abc)]
            C[i, blk] = Ci[0]
            if P is not None:
                P[blk, blk] = Pi
            j += m
        if P is not None:  # stationary start
            factor = psd_factor(0.5 * (P + P.T))
            self._x = factor @ self._rng.standard_normal(n)
        if len(self._cache) >= _CACHE_SIZE:
            self._cache.clear()
        self._cache[(V, h)] = Ad, G, C
        return Ad, G, C

    def step(self, airspeed: float, altitude: float) -> np.ndarray:
        """Gust [u_g, v_g, w_g] in body axes, m/s, for the sample interval starting now.

        Returns C x(k) and advances x(k+1) = A_d x(k) + G w(k) with the discretisation at the given
        airspeed (m/s) and altitude (m), rounded to 0.05 m/s and 0.5 m (the cache key). The filter
        state is kept across changes of V and h.
        """
        if not self.axes:
            self._k += 1
            return np.zeros(3)
        Ad, G, C = self._discrete(*self._inputs(airspeed, altitude))
        y = C @ self._x
        self._x = Ad @ self._x + G @ self._rng.standard_normal(G.shape[1])
        self._k += 1
        return y

    def sample(self, n: int, airspeed: float, altitude: float) -> np.ndarray:
        """``n`` steps at constant airspeed and altitude, shape (n, 3); the same as n calls of step.

        For tests and reports (long realisations): the noise is drawn in one block, which consumes
        the generator exactly as n calls of :meth:`step` do, and the recursion is evaluated in exact
        blocks (:func:`_propagate`); the result equals n calls of :meth:`step` to rounding.
        """
        n = int(n)
        if not self.axes:
            self._k += n
            return np.zeros((n, 3))
        Ad, G, C = self._discrete(*self._inputs(airspeed, altitude))
        W = self._rng.standard_normal((n, G.shape[1])) @ G.T
        X, self._x = _propagate(Ad, self._x, W)
        self._k += n
        return X @ C.T


def _propagate(Ad, x0, U, block=32):
    """States x(0), ..., x(n−1) of x(k+1) = A_d x(k) + U[k], x(0) = x0, and x(n).

    Exact block evaluation, ~6x faster than a Python loop: within a block of L steps,
    x(k+i) = A_dⁱ x(k) + Σ_{j<i} A_d^(i−1−j) U[k+j], the sum being one matrix product for all blocks.
    """
    n, m = U.shape
    if n == 0:
        return np.empty((0, m)), x0
    L = block
    powers = [np.eye(m)]
    for _ in range(L - 1):
        powers.append(Ad @ powers[-1])
    toeplitz = np.zeros((L, m, L, m))
    for i in range(1, L):
        for j in range(i):
            toeplitz[i, :, j, :] = powers[i - 1 - j]
    nb = -(-n // L)
    Up = np.zeros((nb * L, m))
    Up[:n] = U
    Z = (Up.reshape(nb, L * m) @ toeplitz.reshape(L * m, L * m).T).reshape(nb, L, m)
    powers = np.stack(powers)
    X = np.empty((nb, L, m))
    x = x0
    for b in range(nb):
        X[b] = Z[b] + powers @ x
        x = Ad @ X[b, -1] + Up[b * L + L - 1]
    X = X.reshape(-1, m)[:n]
    return X, Ad @ X[-1] + U[-1]


def make_turbulence(section: Mapping | None, T: float, rng: np.random.Generator):
    """Build the turbulence generator of a validated ``disturbance`` section.

    Parameters
    ----------
    section : Mapping or None
        The section as returned by :func:`~msev_cli.disturbances.settings.validate`: ``kind`` and
        every key of that kind. It is not validated again (the run's configuration was validated
        before any work); None means ``kind: none``.
    T : float
        Sampling period, s.
    rng : numpy.random.Generator
        The turbulence's own random stream.

    Returns
    -------
    Turbulence or None
        None for ``kind: none``.
    """
    kind = "none" if section is None else section["kind"]
    if kind == "none":
        return None
    if kind == "paper":
        unit, gain = section["frequency_unit"], section["gain"]

        def filters(V, h):
            abc = paper_abc(unit, V, gain)
            return abc, abc, abc

        return Turbulence(
            filters,
            T,
            rng,
            intensity=PAPER_INTENSITY,
            axes=section["axes"],
            uses_airspeed=unit == "rad/m",
            uses_altitude=False,
        )
    W20 = section["W20"]
    if kind == "dryden":
        variant = section["variant"]

        def filters(V, h):
            return dryden_abc(h, V, W20, variant)

    else:

        def filters(V, h):
            return von_karman_abc(h, V, W20)

    return Turbulence(
        filters,
        T,
        rng,
        intensity=MIL_INTENSITY,
        axes=section["axes"],
        altitude_range=LOW_ALTITUDE_RANGE,
        high_altitude=section["high_altitude"],
    )


def turbulence_factory(section: Mapping, T: float):
    """For a loop plant: None without turbulence (``kind: none``), else ``factory(rng)`` that
    makes the :func:`make_turbulence` generator of each case from its own random stream."""
    if section.get("kind", "none") == "none":
        return None
    return functools.partial(make_turbulence, section, T)
