"""Atmospheric turbulence, the ``disturbance`` config group (issue 5, §6). See docs/turbulence.md.

Four kinds:

``none``
    No turbulence (:func:`make_turbulence` returns ``None``).
``paper``
    The filter G_v(s) of the paper's eq. (35), applied to the u, v and w body-axis components with
    independent unit-intensity white noise. Its frequency unit is explicit: ``rad/m`` (spatial, the
    default; ω = ΩV) or ``rad/s`` (see the "Turbulence filter" erratum).
``dryden``
    MIL-F-8785C Dryden forming filters (or the MIL-HDBK-1797 form of them), with the scale lengths L
    and intensities σ from the low-altitude model and the spatial-to-temporal conversion done with
    the current airspeed.
``von_karman``
    The MIL-F-8785C von Kármán spectra through their common rational approximation (see
    :data:`VK_U_NUM` for the source of the coefficients).

Every filter is a strictly proper continuous-time state-space model driven by continuous white noise
of a stated two-sided intensity q. It is discretised exactly (:func:`discretize`): zero-order hold is
not involved because the input is white noise, so the state transition is ``expm(A T)`` and the process
noise covariance is the exact integral, computed by Van Loan's method. The sampled output then has the
continuous process's variance for every sampling period T.

SciPy is imported inside the functions that use it, so that :func:`validate`, which runs before
every job of a sweep, does not load it (``scipy.signal`` alone pulls in ``scipy.stats``, 0.6 s).

Units are SI: m, s, m/s, rad/s, rad/m. The MIL-spec formulas are in feet and are evaluated in feet
with explicit conversions (:data:`FT`). Randomness comes only from the ``numpy.random.Generator``
passed in.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import numpy as np

from .errors import ConfigError, SimulationFailure
from .validators import as_float

__all__ = [
    "AXES",
    "KINDS",
    "DEFAULTS",
    "Turbulence",
    "TurbulenceScales",
    "discrete_stationary_variance",
    "discretize",
    "dryden_filters",
    "dryden_psd",
    "filter_psd",
    "low_altitude_scales",
    "make_turbulence",
    "paper_filter",
    "stationary_variance",
    "validate",
    "von_karman_filters",
    "von_karman_psd",
]

FT = 0.3048
"""One foot in metres (exact)."""

KINDS = ("none", "paper", "dryden", "von_karman")
AXES = ("u", "v", "w")
FREQUENCY_UNITS = ("rad/m", "rad/s")
DRYDEN_VARIANTS = ("mil-f-8785c", "mil-hdbk-1797")
HIGH_ALTITUDE_POLICIES = ("clamp", "raise")

# Defaults of every key, per kind; conf/disturbance/*.yaml carry the same values.
DEFAULTS = {
    "none": {},
    "paper": {"frequency_unit": "rad/m", "gain": 1.0, "axes": list(AXES)},
    "dryden": {
        "W20": 7.72,  # m/s: 15 kt, "light" turbulence in MIL-F-8785C
        "variant": "mil-f-8785c",
        "high_altitude": "clamp",
        "axes": list(AXES),
    },
    "von_karman": {"W20": 7.72, "high_altitude": "clamp", "axes": list(AXES)},
}

# --- eq. (35) --------------------------------------------------------------------------------
PAPER_K = 0.04127
PAPER_ZEROS = (-0.0157, -0.0042, -0.00159)
PAPER_POLES = (-0.0210, -0.005, -0.00182, -0.001)
_PAPER_NUM = tuple(PAPER_K * np.poly(PAPER_ZEROS))
_PAPER_DEN = tuple(np.poly(PAPER_POLES))
PAPER_INTENSITY = 1.0
"""Eq. (35) is driven by unit-intensity white noise (the paper's "unit variance" white noise)."""

# --- MIL-F-8785C ------------------------------------------------------------------------------
MIL_INTENSITY = math.pi
"""Two-sided intensity of the white noise that drives the MIL forming filters.

With the spectrum definitions below, ∫₀^∞ Φ(ω) dω = σ². A filter H with |H(jω)|² = Φ(ω) driven by
unit two-sided intensity gives (1/2π)∫|H|² dω = σ²/π, so the filters are driven with intensity π.
"""

LOW_ALTITUDE_RANGE = (10.0 * FT, 1000.0 * FT)
"""Altitudes (m) of the MIL-F-8785C low-altitude model: 10 ft to 1000 ft.

Below 10 ft the altitude is held at 10 ft (L_w = h would vanish). Above 1000 ft the specification
interpolates towards its medium/high-altitude model, whose σ comes from a probability-of-exceedance
table that msev does not implement: ``high_altitude: clamp`` holds the 1000 ft values (where the
low-altitude model is isotropic, L = 1000 ft and σ_u = σ_v = σ_w), ``raise`` stops the case.
"""

VK_A = 1.339
"""The constant 1.339 of the MIL-F-8785C von Kármán spectra."""

# Rational approximations of the von Kármán spectra, in descending powers of s' = (L/V) s, as given in
# the public reference notes, MIL-F-8785C von Kármán rational fit ("the rational approximations in
# common use"; the forming filters of the MATLAB Aerospace Blockset "Von Karman Wind Turbulence Model
# (Continuous)", whose documentation cites MIL-F-8785C and MIL-HDBK-1797, are of this form; the
# coefficients were not re-checked against that page. Fits of this kind are discussed by Campbell,
# "Monte Carlo turbulence simulation using rational approximations to von Karman spectra", AIAA J.
# 24(1), 1986, not confirmed here as the origin of these numbers):
#   H_u(s) = σ_u √(2L_u/(πV)) (1 + 0.25 s') / (1 + 1.357 s' + 0.1987 s'²)
#   H_v(s) = σ_v √(L_v/(πV)) (1 + 2.7478 s' + 0.3398 s'²) / (1 + 2.9958 s' + 1.9754 s'² + 0.1539 s'³)
# |H|² is within 1 dB of the analytic spectrum for LΩ < 32 (u) and LΩ < 48 (v, w), within 0.07 dB
# for LΩ < 1 (tests/test_disturbances.py checks both). They roll off as ω⁻² instead of ω⁻⁵ᐟ³, so
# their variance is 3.1 % (u) and 3.8 % (v, w) below σ².
VK_U_NUM = (0.25, 1.0)
VK_U_DEN = (0.1987, 1.357, 1.0)
VK_VW_NUM = (0.3398, 2.7478, 1.0)
VK_VW_DEN = (0.1539, 1.9754, 2.9958, 1.0)

_SQRT3 = math.sqrt(3.0)
# The filters are evaluated at the airspeed and altitude rounded to these grids (m/s, m), which key
# the discretisation cache: 0.2 % of the airspeed and 0.5 % of the altitude at 25 m/s and 100 m.
_V_PER = 20.0  # 1/0.05 m/s
_H_PER = 2.0  # 1/0.5 m
_CACHE_SIZE = 4096


class TurbulenceScales(NamedTuple):
    """Scale lengths and intensities of the three components.

    Attributes
    ----------
    L : tuple of float
        (L_u, L_v, L_w) in m.
    sigma : tuple of float
        (σ_u, σ_v, σ_w) in m/s.
    """

    L: tuple
    sigma: tuple


# --- realisations -----------------------------------------------------------------------------


@functools.lru_cache(maxsize=64)
def _realise(num: tuple, den: tuple):
    """Balanced controllable-canonical realisation (a, b, c) of the strictly proper num/den.

    Cached (the arrays are read-only): re-discretising after a change of airspeed or altitude only
    rescales these matrices.
    """
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    if len(num) >= len(den):
        raise ValueError("the filter must be strictly proper (white noise input)")
    from scipy import linalg, signal

    A, B, C, _ = signal.tf2ss(num, den)
    # Diagonal similarity x = S x'; the companion form of eq. (35) is badly scaled (cond of the
    # Lyapunov solution ~1e14 without it, ~8 with it).
    A, (scale, _) = linalg.matrix_balance(A, permute=False, separate=True)
    out = (A, B / scale[:, None], C * scale[None, :])
    for m in out:
        m.setflags(write=False)
    return out


def _forming_abc(num, den, sigma, L, airspeed, k):
    """(A, B, C) of H(s) = σ √(k L/(πV)) R(τ s), τ = L/V, R = num/den in descending powers of τ s.

    The realisation uses the normalised state ξ of R in the time t/τ: A = a/τ, B = b/√τ,
    C = σ √(k/π) c. The stationary covariance of ξ (intensity π) does not depend on σ, L or V, so the
    state stays valid when the airspeed or the altitude changes.
    """
    a, b, c = _realise(tuple(num), tuple(den))
    tau = L / airspeed
    return a / tau, b / math.sqrt(tau), sigma * math.sqrt(k / math.pi) * c


def _ss(abc):
    from scipy import signal

    A, B, C = abc
    return signal.StateSpace(A, B, C, np.zeros((1, 1)))


def _paper_abc(frequency_unit, airspeed, gain):
    if frequency_unit not in FREQUENCY_UNITS:
        raise ValueError(f"frequency_unit must be one of {FREQUENCY_UNITS}, not {frequency_unit!r}")
    A, B, C = _realise(_PAPER_NUM, _PAPER_DEN)
    C = gain * C
    if frequency_unit == "rad/m":
        if airspeed is None or not (math.isfinite(airspeed) and airspeed > 0):
            raise ValueError(f"rad/m needs a finite airspeed > 0 (m/s), got {airspeed!r}")
        A, B = airspeed * A, math.sqrt(airspeed) * B
    return A, B, C


def paper_filter(frequency_unit="rad/m", airspeed=None, gain=1.0):
    """Eq. (35): G_v(s) = K Π(s − zᵢ)/Π(s − pᵢ) as a continuous state-space model.

    K = 0.04127, zeros −0.0157, −0.0042, −0.00159, poles −0.0210, −0.005, −0.00182, −0.001
    (Mišković 1999, as quoted by the paper). DC gain 22.642; driven by unit-intensity white noise
    (:data:`PAPER_INTENSITY`) its output has standard deviation 0.5684 (times ``gain``).

    Parameters
    ----------
    frequency_unit : {"rad/m", "rad/s"}
        Unit of the zeros and poles. ``"rad/s"``: G_v is a temporal filter (pole time constants
        47.6 s to 1000 s). ``"rad/m"``: G_v is a filter in the spatial frequency Ω, converted with
        ω = ΩV and Φ(ω) = Φ(Ω)/V, i.e. the temporal filter is G_v(s/V)/√V, whose poles are V pᵢ and
        whose output variance does not depend on V.
    airspeed : float, optional
        V in m/s, required for ``"rad/m"``, ignored for ``"rad/s"``.
    gain : float
        Scale factor on the output.

    Returns
    -------
    scipy.signal.StateSpace
        Continuous-time, output in m/s. For ``"rad/m"`` the state is the spatial filter state:
        A = V A_s, B = √V B_s, C = C_s.
    """
    return _ss(_paper_abc(frequency_unit, airspeed, gain))


def low_altitude_scales(altitude, W20, variant="mil-f-8785c"):
    """MIL-F-8785C low-altitude scale lengths and intensities.

    With h in ft: L_w = h, L_u = L_v = h/(0.177 + 0.000823 h)^1.2, σ_w = 0.1 W20,
    σ_u = σ_v = σ_w/(0.177 + 0.000823 h)^0.4. MIL-HDBK-1797 uses L_v = L_u/2 and L_w = h/2 (and
    writes its v, w filters with 2L, so the translational spectra are the same).

    Parameters
    ----------
    altitude : float
        h in m, within :data:`LOW_ALTITUDE_RANGE` (10 ft to 1000 ft).
    W20 : float
        Mean wind speed at 20 ft, m/s (σ is proportional to it, so its unit is σ's unit).
    variant : {"mil-f-8785c", "mil-hdbk-1797"}

    Returns
    -------
    TurbulenceScales
        L in m, σ in m/s.
    """
    lo, hi = LOW_ALTITUDE_RANGE
    if not (lo - 1e-9 <= altitude <= hi + 1e-9):
        raise ValueError(
            f"altitude {altitude!r} m is outside the low-altitude model [{lo}, {hi}] m"
        )
    if variant not in DRYDEN_VARIANTS:
        raise ValueError(f"variant must be one of {DRYDEN_VARIANTS}, not {variant!r}")
    h = altitude / FT  # ft
    f = 0.177 + 0.000823 * h
    L_u = h / f**1.2  # ft
    L_v, L_w = (L_u, h) if variant == "mil-f-8785c" else (L_u / 2.0, h / 2.0)
    sigma_w = 0.1 * W20
    sigma_u = sigma_w / f**0.4
    return TurbulenceScales((L_u * FT, L_v * FT, L_w * FT), (sigma_u, sigma_u, sigma_w))


def dryden_filters(altitude, airspeed, W20, variant="mil-f-8785c"):
    """MIL-F-8785C Dryden forming filters (H_u, H_v, H_w), to be driven with intensity π.

    MIL-F-8785C:
        H_u(s) = σ_u √(2L_u/(πV)) / (1 + (L_u/V) s),
        H_v(s) = σ_v √(L_v/(πV)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)², H_w likewise.
    MIL-HDBK-1797 (with its L_v = L_u/2, L_w = h/2):
        H_v(s) = σ_v √(2L_v/(πV)) (1 + 2√3 (L_v/V) s) / (1 + 2 (L_v/V) s)², H_w likewise.

    Parameters
    ----------
    altitude, airspeed, W20 : float
        h in m, V in m/s, wind at 20 ft in m/s.
    variant : {"mil-f-8785c", "mil-hdbk-1797"}

    Returns
    -------
    tuple of scipy.signal.StateSpace
        (H_u, H_v, H_w), output in m/s, |H(jω)|² = :func:`dryden_psd`.
    """
    return tuple(_ss(abc) for abc in _dryden_abc(altitude, airspeed, W20, variant))


def _dryden_abc(altitude, airspeed, W20, variant):
    _check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, variant)
    H_u = _forming_abc((1.0,), (1.0, 1.0), s_u, L_u, airspeed, 2.0)
    if variant == "mil-f-8785c":
        num, den, k = (_SQRT3, 1.0), (1.0, 2.0, 1.0), 1.0
    else:  # (1 + 2√3 τs)/(1 + 2τs)²
        num, den, k = (2.0 * _SQRT3, 1.0), (4.0, 4.0, 1.0), 2.0
    H_v = _forming_abc(num, den, s_v, L_v, airspeed, k)
    H_w = _forming_abc(num, den, s_w, L_w, airspeed, k)
    return H_u, H_v, H_w


def von_karman_filters(altitude, airspeed, W20):
    """Rational approximations (H_u, H_v, H_w) of the MIL-F-8785C von Kármán spectra.

    H_u(s) = σ_u √(2L_u/(πV)) (1 + 0.25τs)/(1 + 1.357τs + 0.1987τ²s²), τ = L_u/V;
    H_v(s) = σ_v √(L_v/(πV)) (1 + 2.7478τs + 0.3398τ²s²)/(1 + 2.9958τs + 1.9754τ²s² + 0.1539τ³s³),
    τ = L_v/V; H_w likewise with L_w, σ_w. Coefficients as given in the public reference notes
    (MIL-F-8785C von Kármán rational fit), see :data:`VK_U_NUM`. Scales from
    :func:`low_altitude_scales` (MIL-F-8785C). Driven with intensity π.

    Returns
    -------
    tuple of scipy.signal.StateSpace
        (H_u, H_v, H_w), output in m/s.
    """
    return tuple(_ss(abc) for abc in _von_karman_abc(altitude, airspeed, W20))


def _von_karman_abc(altitude, airspeed, W20):
    _check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, "mil-f-8785c")
    return (
        _forming_abc(VK_U_NUM, VK_U_DEN, s_u, L_u, airspeed, 2.0),
        _forming_abc(VK_VW_NUM, VK_VW_DEN, s_v, L_v, airspeed, 1.0),
        _forming_abc(VK_VW_NUM, VK_VW_DEN, s_w, L_w, airspeed, 1.0),
    )


def _check_airspeed(airspeed):
    if not (math.isfinite(airspeed) and airspeed > 0):
        raise ValueError(f"airspeed must be finite and > 0 (m/s), got {airspeed!r}")


# --- analytic spectra -------------------------------------------------------------------------


def dryden_psd(omega, altitude, airspeed, W20, variant="mil-f-8785c"):
    """One-sided temporal Dryden spectra Φ_u, Φ_v, Φ_w (MIL-F-8785C), ∫₀^∞ Φ(ω) dω = σ².

    In the spatial frequency Ω (rad/m): Φ_u(Ω) = σ_u² (2L_u/π)/(1 + (L_uΩ)²),
    Φ_v(Ω) = σ_v² (L_v/π)(1 + 3(L_vΩ)²)/(1 + (L_vΩ)²)² (MIL-HDBK-1797, with its own L_v:
    σ_v² (2L_v/π)(1 + 12(L_vΩ)²)/(1 + 4(L_vΩ)²)²); Φ_w likewise. In time Ω = ω/V and
    Φ(ω) = Φ(Ω)/V.

    Parameters
    ----------
    omega : array_like
        ω in rad/s, ≥ 0.
    altitude, airspeed, W20 : float
        h in m, V in m/s, W20 in m/s.
    variant : {"mil-f-8785c", "mil-hdbk-1797"}

    Returns
    -------
    numpy.ndarray
        Shape (3, len(omega)), (m/s)² per rad/s.
    """
    _check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, variant)
    Om = np.asarray(omega, dtype=float) / airspeed
    out = np.empty((3,) + Om.shape)
    out[0] = s_u**2 * (2.0 * L_u / math.pi) / (1.0 + (L_u * Om) ** 2)
    for i, (L, s) in enumerate(((L_v, s_v), (L_w, s_w)), start=1):
        x2 = (L * Om) ** 2
        if variant == "mil-f-8785c":
            out[i] = s**2 * (L / math.pi) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2
        else:
            out[i] = s**2 * (2.0 * L / math.pi) * (1.0 + 12.0 * x2) / (1.0 + 4.0 * x2) ** 2
    return out / airspeed


def von_karman_psd(omega, altitude, airspeed, W20):
    """One-sided temporal von Kármán spectra (MIL-F-8785C), ∫₀^∞ Φ(ω) dω = σ².

    Φ_u(Ω) = σ_u² (2L_u/π)/(1 + (1.339 L_u Ω)²)^(5/6),
    Φ_v(Ω) = σ_v² (L_v/π)(1 + (8/3)(1.339 L_v Ω)²)/(1 + (1.339 L_v Ω)²)^(11/6), Φ_w likewise;
    Ω = ω/V, Φ(ω) = Φ(Ω)/V. Scales from :func:`low_altitude_scales` (MIL-F-8785C).

    Returns
    -------
    numpy.ndarray
        Shape (3, len(omega)), (m/s)² per rad/s.
    """
    _check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, "mil-f-8785c")
    Om = np.asarray(omega, dtype=float) / airspeed
    out = np.empty((3,) + Om.shape)
    out[0] = s_u**2 * (2.0 * L_u / math.pi) / (1.0 + (VK_A * L_u * Om) ** 2) ** (5.0 / 6.0)
    for i, (L, s) in enumerate(((L_v, s_v), (L_w, s_w)), start=1):
        x2 = (VK_A * L * Om) ** 2
        out[i] = s**2 * (L / math.pi) * (1.0 + (8.0 / 3.0) * x2) / (1.0 + x2) ** (11.0 / 6.0)
    return out / airspeed


def filter_psd(system, omega, intensity=1.0):
    """One-sided output spectrum (q/π)|H(jω)|² of a SISO filter driven by white noise of intensity q.

    Same convention as :func:`dryden_psd`: ∫₀^∞ Φ(ω) dω is the output variance.
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    omega = np.asarray(omega, dtype=float)
    jw = 1j * omega.reshape(-1, 1, 1)
    X = np.linalg.solve(jw * np.eye(A.shape[0]) - A, np.broadcast_to(B, (jw.shape[0],) + B.shape))
    H = (C @ X)[:, 0, 0] + D[0, 0]
    return intensity / math.pi * np.abs(H.reshape(omega.shape)) ** 2


# --- discretisation and variances -------------------------------------------------------------


def discretize(A, B, C, D, T, intensity=1.0):
    """Exact discretisation of dx = A x dt + B dW (white noise of two-sided intensity q), y = C x.

    Van Loan (1978): with M = [[−A, B q Bᵀ], [0, Aᵀ]] T and F = expm(M), the transition is
    A_d = F₂₂ᵀ = expm(A T) and the process-noise covariance is
    Q_d = ∫₀ᵀ e^{Aτ} B q Bᵀ e^{Aᵀτ} dτ = A_d F₁₂. The samples x(kT) then satisfy exactly
    x(k+1) = A_d x(k) + G w(k), w(k) ~ N(0, I), with G Gᵀ = Q_d.

    Parameters
    ----------
    A, B, C, D : array_like
        Continuous state-space model; D must be zero (white noise through a feedthrough has
        infinite variance).
    T : float
        Sampling period, s, > 0.
    intensity : float or array_like
        Two-sided spectral intensity q of the white noise (scalar, or a matrix for several inputs).

    Returns
    -------
    Ad, G, C, D : numpy.ndarray
        G is the lower Cholesky factor of Q_d (a symmetric eigen-factor if Q_d is numerically
        singular, as for very slow filters with a short T).
    """
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    if np.any(D != 0.0):
        raise ValueError("D must be zero: white noise through a feedthrough has infinite variance")
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"T must be finite and > 0, got {T!r}")
    from scipy.linalg import expm

    n = A.shape[0]
    M = np.block([[-A, _noise_input(B, intensity)], [np.zeros((n, n)), A.T]]) * T
    F = expm(M)
    Ad = F[n:, n:].T
    Qd = Ad @ F[:n, n:]
    return Ad, _sqrt_psd(0.5 * (Qd + Qd.T)), C, D


def _noise_input(B, intensity):
    """B q Bᵀ for a scalar q (independent inputs of equal intensity) or an intensity matrix q."""
    q = np.asarray(intensity, dtype=float)
    return (float(q) * B @ B.T) if q.ndim == 0 or q.size == 1 else B @ np.atleast_2d(q) @ B.T


def _sqrt_psd(Q):
    """A factor G with G Gᵀ = Q for a symmetric positive semi-definite Q."""
    try:
        return np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(Q)
        return V * np.sqrt(np.clip(lam, 0.0, None))[None, :]


def stationary_variance(A, B, C, intensity=1.0):
    """Stationary output covariance C P Cᵀ, A P + P Aᵀ + B q Bᵀ = 0 (continuous Lyapunov).

    Returns a float for a single output, else the output covariance matrix.
    """
    from scipy.linalg import solve_continuous_lyapunov

    A, B, C = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C))
    P = solve_continuous_lyapunov(A, -_noise_input(B, intensity))
    out = C @ P @ C.T
    return float(out[0, 0]) if out.shape == (1, 1) else out


def discrete_stationary_variance(Ad, G, C):
    """Stationary output covariance C P Cᵀ, P = A_d P A_dᵀ + G Gᵀ (discrete Lyapunov)."""
    from scipy.linalg import solve_discrete_lyapunov

    Ad, G, C = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (Ad, G, C))
    P = solve_discrete_lyapunov(Ad, G @ G.T)
    out = C @ P @ C.T
    return float(out[0, 0]) if out.shape == (1, 1) else out


# --- the simulation object --------------------------------------------------------------------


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
        clamped (with one warning) or :class:`~msev_cli.errors.SimulationFailure` is raised,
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
                    warnings.warn(
                        f"turbulence: altitude {h:.1f} m above {hi:.1f} m (1000 ft); using the "
                        "1000 ft scales and intensities (disturbance.high_altitude=clamp)",
                        RuntimeWarning,
                        stacklevel=3,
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
        from scipy.linalg import solve_continuous_lyapunov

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
                    Pi = solve_continuous_lyapunov(A, -_noise_input(B, self.intensity))
                done[id(abc)] = Adi, Gi, Pi
            Ad[blk, blk], G[blk, blk], Pi = done[id(abc)]
            C[i, blk] = Ci[0]
            if P is not None:
                P[blk, blk] = Pi
            j += m
        if P is not None:  # stationary start
            factor = _sqrt_psd(0.5 * (P + P.T))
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


# --- configuration ----------------------------------------------------------------------------

_KEYS = {kind: set(d) | {"kind"} for kind, d in DEFAULTS.items()}


def _settings(section: Mapping | None) -> dict:
    """Validated settings of a ``disturbance`` section, defaults filled in."""
    if section is None:
        return {"kind": "none"}
    if not isinstance(section, Mapping):
        raise ConfigError("disturbance", section, "must be a mapping with a 'kind' key")
    kind = section.get("kind")
    if not isinstance(kind, str) or kind not in KINDS:
        raise ConfigError("disturbance.kind", kind, f"must be one of {', '.join(KINDS)}")
    for key in section:
        if key not in _KEYS[kind]:
            allowed = ", ".join(sorted(_KEYS[kind]))
            raise ConfigError(
                f"disturbance.{key}", section[key], f"is not a key of kind {kind} ({allowed})"
            )
    out = {"kind": kind, **DEFAULTS[kind]}
    out.update({k: section[k] for k in section})

    def choice(key, options):
        if out[key] not in options:
            raise ConfigError(
                f"disturbance.{key}", out[key], f"must be one of {', '.join(options)}"
            )

    if "frequency_unit" in out:
        choice("frequency_unit", FREQUENCY_UNITS)
    if "gain" in out:
        out["gain"] = as_float("disturbance.gain", out["gain"], low=0.0)
    if "W20" in out:
        value = out["W20"]
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value < 0:
            raise ConfigError("disturbance.W20", value, "must be >= 0 (wind speed at 20 ft, m/s)")
        out["W20"] = as_float("disturbance.W20", value, low=0.0)
    if "variant" in out:
        choice("variant", DRYDEN_VARIANTS)
    if "high_altitude" in out:
        choice("high_altitude", HIGH_ALTITUDE_POLICIES)
    if "axes" in out:
        axes = out["axes"]
        if (
            isinstance(axes, (str, bytes))
            or not isinstance(axes, Sequence)
            or not all(isinstance(a, str) and a in AXES for a in axes)
            or len(set(axes)) != len(axes)
        ):
            raise ConfigError(
                "disturbance.axes", axes, "must be a list of distinct names from u, v, w"
            )
        out["axes"] = [a for a in AXES if a in axes]
    return out


def validate(section: Mapping | None) -> dict:
    """Check a ``disturbance`` section; raise :class:`~msev_cli.errors.ConfigError` naming the key.

    ``kind`` must be one of :data:`KINDS`; the other keys must belong to that kind (see
    :data:`DEFAULTS` and docs/turbulence.md); missing keys take their defaults. Returns the
    section normalised, defaults filled in.
    """
    return _settings(section)


def make_turbulence(section: Mapping | None, T: float, rng: np.random.Generator):
    """Build the turbulence generator of a ``disturbance`` section.

    Parameters
    ----------
    section : Mapping or None
        The ``disturbance`` config section; None means ``kind: none``.
    T : float
        Sampling period, s.
    rng : numpy.random.Generator
        The turbulence's own random stream.

    Returns
    -------
    Turbulence or None
        None for ``kind: none``.
    """
    s = _settings(section)
    kind = s["kind"]
    if kind == "none":
        return None
    if kind == "paper":
        unit, gain = s["frequency_unit"], s["gain"]

        def filters(V, h):
            abc = _paper_abc(unit, V, gain)
            return abc, abc, abc

        return Turbulence(
            filters,
            T,
            rng,
            intensity=PAPER_INTENSITY,
            axes=s["axes"],
            uses_airspeed=unit == "rad/m",
            uses_altitude=False,
        )
    W20 = s["W20"]
    if kind == "dryden":
        variant = s["variant"]

        def filters(V, h):
            return _dryden_abc(h, V, W20, variant)

    else:

        def filters(V, h):
            return _von_karman_abc(h, V, W20)

    return Turbulence(
        filters,
        T,
        rng,
        intensity=MIL_INTENSITY,
        axes=s["axes"],
        altitude_range=LOW_ALTITUDE_RANGE,
        high_altitude=s["high_altitude"],
    )
