"""MIL-F-8785C low-altitude turbulence: scale lengths, intensities and analytic spectra.

The low-altitude model (10 ft to 1000 ft) gives the scale lengths L and intensities σ of the three
body-axis components from the altitude h and the mean wind speed at 20 ft, W20
(:func:`low_altitude_scales`). The Dryden (:func:`dryden_psd`) and von Kármán
(:func:`von_karman_psd`) spectra are written in the spatial frequency Ω (rad/m) and converted to
time with the current airspeed V: ω = ΩV, Φ(ω) = Φ(Ω)/V. All spectra are one-sided, normalised so
that ∫₀^∞ Φ(ω) dω = σ². The forming filters whose |H(jω)|² these are live in
:mod:`msev_cli.disturbances.filters`.

Units are SI (m, s, m/s, rad/s, rad/m). The MIL-spec formulas are in feet and are evaluated in
feet with explicit conversions (:data:`FT`). numpy only; no SciPy.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .settings import DRYDEN_VARIANTS

__all__ = [
    "FT",
    "LOW_ALTITUDE_RANGE",
    "VK_A",
    "TurbulenceScales",
    "check_airspeed",
    "dryden_psd",
    "low_altitude_scales",
    "von_karman_psd",
]

FT = 0.3048
"""One foot in metres (exact)."""

LOW_ALTITUDE_RANGE = (10.0 * FT, 1000.0 * FT)
"""Altitudes (m) of the MIL-F-8785C low-altitude model: 10 ft to 1000 ft.

Below 10 ft the altitude is held at 10 ft (L_w = h would vanish). Above 1000 ft the specification
interpolates towards its medium/high-altitude model, whose σ comes from a probability-of-exceedance
table that msev does not implement: ``high_altitude: clamp`` holds the 1000 ft values (where the
low-altitude model is isotropic, L = 1000 ft and σ_u = σ_v = σ_w), ``raise`` stops the case.
"""

VK_A = 1.339
"""The constant 1.339 of the MIL-F-8785C von Kármán spectra."""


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


def check_airspeed(airspeed):
    """Raise ValueError unless the airspeed V (m/s) is finite and > 0 (the spectra divide by it)."""
    if not (math.isfinite(airspeed) and airspeed > 0):
        raise ValueError(f"airspeed must be finite and > 0 (m/s), got {airspeed!r}")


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
    check_airspeed(airspeed)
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

    Parameters
    ----------
    omega : array_like
        ω in rad/s, ≥ 0.
    altitude, airspeed, W20 : float
        h in m, V in m/s, W20 in m/s.

    Returns
    -------
    numpy.ndarray
        Shape (3, len(omega)), (m/s)² per rad/s.
    """
    check_airspeed(airspeed)
    (L_u, L_v, L_w), (s_u, s_v, s_w) = low_altitude_scales(altitude, W20, "mil-f-8785c")
    Om = np.asarray(omega, dtype=float) / airspeed
    out = np.empty((3,) + Om.shape)
    out[0] = s_u**2 * (2.0 * L_u / math.pi) / (1.0 + (VK_A * L_u * Om) ** 2) ** (5.0 / 6.0)
    for i, (L, s) in enumerate(((L_v, s_v), (L_w, s_w)), start=1):
        x2 = (VK_A * L * Om) ** 2
        out[i] = s**2 * (L / math.pi) * (1.0 + (8.0 / 3.0) * x2) / (1.0 + x2) ** (11.0 / 6.0)
    return out / airspeed
