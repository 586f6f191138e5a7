"""The forming filters: eq. (35), the MIL-F-8785C Dryden filters and the von Kármán rational fits.

Every filter is a strictly proper continuous-time single-input single-output state-space model
(A, B, C), without feedthrough, driven by continuous white noise of a stated two-sided intensity q:
:data:`PAPER_INTENSITY` for eq. (35), :data:`MIL_INTENSITY` for the MIL models. Their output
spectra are the analytic spectra of :mod:`msev_cli.disturbances.spectra` (Dryden exactly, von
Kármán within the accuracy of the fit); their exact sampling is in
:mod:`msev_cli.disturbances.discretization`.

Two forms of each filter:

- ``*_abc`` functions return the matrices (A, B, C) as numpy arrays, in state coordinates that keep
  their meaning when the airspeed or the altitude changes (the gust generator uses these);
- :func:`paper_filter`, :func:`dryden_filters` and :func:`von_karman_filters` return
  ``scipy.signal.StateSpace`` objects of the same matrices.

SciPy is imported inside the functions that use it (``scipy.signal`` alone pulls in ``scipy.stats``,
0.6 s).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .settings import FREQUENCY_UNITS
from .spectra import check_airspeed, low_altitude_scales

__all__ = [
    "MIL_INTENSITY",
    "PAPER_INTENSITY",
    "PAPER_K",
    "PAPER_POLES",
    "PAPER_ZEROS",
    "VK_U_DEN",
    "VK_U_NUM",
    "VK_VW_DEN",
    "VK_VW_NUM",
    "dryden_abc",
    "dryden_filters",
    "paper_abc",
    "paper_filter",
    "von_karman_abc",
    "von_karman_filters",
]

# --- eq. (35) --------------------------------------------------------------------------------
PAPER_K = 0.04127
"""Eq. (35): the gain K of G_v(s)."""
PAPER_ZEROS = (-0.0157, -0.0042, -0.00159)
"""Eq. (35): the zeros of G_v(s), in the unit ``disturbance.frequency_unit``."""
PAPER_POLES = (-0.0210, -0.005, -0.00182, -0.001)
"""Eq. (35): the poles of G_v(s), in the unit ``disturbance.frequency_unit``."""
_PAPER_NUM = tuple(PAPER_K * np.poly(PAPER_ZEROS))
_PAPER_DEN = tuple(np.poly(PAPER_POLES))
PAPER_INTENSITY = 1.0
"""Eq. (35) is driven by unit-intensity white noise (the paper's "unit variance" white noise)."""

# --- MIL-F-8785C ------------------------------------------------------------------------------
MIL_INTENSITY = math.pi
"""Two-sided intensity of the white noise that drives the MIL forming filters.

With the spectrum definitions of :mod:`~msev_cli.disturbances.spectra`, ∫₀^∞ Φ(ω) dω = σ². A filter
H with |H(jω)|² = Φ(ω) driven by unit two-sided intensity gives (1/2π)∫|H|² dω = σ²/π, so the
filters are driven with intensity π.
"""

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


def _state_space(abc):
    """``scipy.signal.StateSpace`` of (A, B, C), D = 0."""
    from scipy import signal

    A, B, C = abc
    return signal.StateSpace(A, B, C, np.zeros((1, 1)))


# --- eq. (35) ---------------------------------------------------------------------------------


def paper_abc(frequency_unit, airspeed, gain):
    """Eq. (35): (A, B, C) of G_v, temporal, as described in :func:`paper_filter`."""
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
    return _state_space(paper_abc(frequency_unit, airspeed, gain))


# --- MIL-F-8785C Dryden -----------------------------------------------------------------------


def dryden_abc(altitude, airspeed, W20, variant):
    """(A, B, C) of the Dryden filters (H_u, H_v, H_w), as described in :func:`dryden_filters`."""
    check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, variant)
    H_u = _forming_abc((1.0,), (1.0, 1.0), s_u, L_u, airspeed, 2.0)
    if variant == "mil-f-8785c":
        num, den, k = (_SQRT3, 1.0), (1.0, 2.0, 1.0), 1.0
    else:  # (1 + 2√3 τs)/(1 + 2τs)²
        num, den, k = (2.0 * _SQRT3, 1.0), (4.0, 4.0, 1.0), 2.0
    H_v = _forming_abc(num, den, s_v, L_v, airspeed, k)
    H_w = _forming_abc(num, den, s_w, L_w, airspeed, k)
    return H_u, H_v, H_w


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
        (H_u, H_v, H_w), output in m/s,
        |H(jω)|² = :func:`~msev_cli.disturbances.spectra.dryden_psd`.
    """
    return tuple(_state_space(abc) for abc in dryden_abc(altitude, airspeed, W20, variant))


# --- MIL-F-8785C von Kármán -------------------------------------------------------------------


def von_karman_abc(altitude, airspeed, W20):
    """(A, B, C) of the von Kármán fits (H_u, H_v, H_w), as in :func:`von_karman_filters`."""
    check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, "mil-f-8785c")
    return (
        _forming_abc(VK_U_NUM, VK_U_DEN, s_u, L_u, airspeed, 2.0),
        _forming_abc(VK_VW_NUM, VK_VW_DEN, s_v, L_v, airspeed, 1.0),
        _forming_abc(VK_VW_NUM, VK_VW_DEN, s_w, L_w, airspeed, 1.0),
    )


def von_karman_filters(altitude, airspeed, W20):
    """Rational approximations (H_u, H_v, H_w) of the MIL-F-8785C von Kármán spectra.

    H_u(s) = σ_u √(2L_u/(πV)) (1 + 0.25τs)/(1 + 1.357τs + 0.1987τ²s²), τ = L_u/V;
    H_v(s) = σ_v √(L_v/(πV)) (1 + 2.7478τs + 0.3398τ²s²)/(1 + 2.9958τs + 1.9754τ²s² + 0.1539τ³s³),
    τ = L_v/V; H_w likewise with L_w, σ_w. Coefficients as given in the public reference notes
    (MIL-F-8785C von Kármán rational fit), see :data:`VK_U_NUM`. Scales from
    :func:`~msev_cli.disturbances.spectra.low_altitude_scales` (MIL-F-8785C). Driven with
    intensity π.

    Parameters
    ----------
    altitude, airspeed, W20 : float
        h in m, V in m/s, wind at 20 ft in m/s.

    Returns
    -------
    tuple of scipy.signal.StateSpace
        (H_u, H_v, H_w), output in m/s.
    """
    return tuple(_state_space(abc) for abc in von_karman_abc(altitude, airspeed, W20))
