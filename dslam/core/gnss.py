"""GNSS fixes as domain types: a WGS-84 fix (what a receiver gives and a message carries), the same fix in
the team's local east-north-up frame, and the conversions between them about one datum the whole team
agrees on (``gnss.datum`` in the config), with pymap3d.

Frames: ``enu``, metres east, north and up of the datum. A simulated world's frame is taken as ``enu``
(x east, y north, z up); on real data the fixes come from the receiver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d


@dataclass(frozen=True)
class GnssFix:
    """A WGS-84 fix: latitude and longitude (degrees), altitude (m) and 1-sigma horizontal and vertical
    errors (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    sigma_h_m: float
    sigma_v_m: float


@dataclass(frozen=True)
class GnssObs:
    """One fix in the team's local frame: position (3,) in ``enu`` (m) and its 1-sigmas (3,) (m)."""

    p_enu: np.ndarray
    sigmas: np.ndarray


def to_enu(fix: GnssFix, datum) -> GnssObs:
    """A WGS-84 fix as a position in ``enu`` about ``datum`` (lat deg, lon deg, alt m)."""
    e, n, u = pymap3d.geodetic2enu(fix.lat_deg, fix.lon_deg, fix.alt_m, *datum)
    return GnssObs(np.array([e, n, u], float), np.array([fix.sigma_h_m, fix.sigma_h_m, fix.sigma_v_m], float))


def from_enu(p_enu: np.ndarray, datum, sigma_h_m: float, sigma_v_m: float) -> GnssFix:
    """The WGS-84 fix of a position in ``enu`` (m) about ``datum``."""
    lat, lon, alt = pymap3d.enu2geodetic(*(float(v) for v in p_enu[:3]), *datum)
    return GnssFix(float(lat), float(lon), float(alt), float(sigma_h_m), float(sigma_v_m))


MIN_SIGMA_M = 1e-3


def plausible(fix: GnssFix) -> str | None:
    """What is wrong with a fix from outside (None if nothing): finite, on the globe, sigmas from
    ``MIN_SIGMA_M`` (no receiver is better; a smaller one makes the pose graph indeterminate) to 10 km."""
    values = (fix.lat_deg, fix.lon_deg, fix.alt_m, fix.sigma_h_m, fix.sigma_v_m)
    if not all(np.isfinite(values)):
        return "GNSS fix is not finite"
    if abs(fix.lat_deg) > 90 or abs(fix.lon_deg) > 180 or not -1e4 < fix.alt_m < 1e5:
        return f"GNSS fix ({fix.lat_deg}, {fix.lon_deg}, {fix.alt_m}) is off the globe"
    if not (MIN_SIGMA_M <= fix.sigma_h_m <= 1e4 and MIN_SIGMA_M <= fix.sigma_v_m <= 1e4):
        return (f"GNSS fix sigmas ({fix.sigma_h_m:.3g}, {fix.sigma_v_m:.3g} m) must lie in "
                f"[{MIN_SIGMA_M}, 1e4] m")
    return None
