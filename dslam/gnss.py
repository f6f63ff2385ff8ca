"""GNSS fixes as the team uses them: WGS-84 fixes (what a receiver gives and a message carries) to and from
local east-north-up coordinates about one datum the whole team agrees on (``gnss.datum`` in the config),
with pymap3d's conversions.

Frames: ``enu``, metres east, north and up of the datum. A simulated world's frame is taken as ``enu``
(x east, y north, z up); on real data the fixes come from the receiver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from pydantic import BaseModel, ConfigDict, Field

from dslam.comm.messages import GnssFix


class GnssConfig(BaseModel):
    """The optional GNSS-prior mode (Han et al. initialise their robots with RTK).

    ``simulate``: the simulator adds a noisy fix to every ``every_frames``-th scan (ground truth + Gaussian
    noise of ``sigma_h_m`` / ``sigma_v_m``). ``use``: robots put fixes (their own, and those their peers'
    submaps carry) into their back end; fixes are sent with the submaps either way.
    Defaults are an RTK-fixed receiver: 3 cm horizontal, 6 cm vertical.
    """

    model_config = ConfigDict(extra="forbid")
    simulate: bool = False
    use: bool = True
    sigma_h_m: float = Field(0.03, gt=0, le=100)
    sigma_v_m: float = Field(0.06, gt=0, le=100)
    every_frames: int = Field(1, ge=1, description="a fix every this many scans (10 Hz scans: 1 = 10 Hz)")
    datum: tuple[float, float, float] = Field((49.0114, 8.4165, 115.0),
                                              description="lat deg, lon deg, alt m of the ENU origin (Karlsruhe)")
    seed: int = 0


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


def plausible(fix: GnssFix) -> str | None:
    """What is wrong with a fix from outside (None if nothing): finite, on the globe, positive sigmas."""
    values = (fix.lat_deg, fix.lon_deg, fix.alt_m, fix.sigma_h_m, fix.sigma_v_m)
    if not all(np.isfinite(values)):
        return "GNSS fix is not finite"
    if abs(fix.lat_deg) > 90 or abs(fix.lon_deg) > 180 or not -1e4 < fix.alt_m < 1e5:
        return f"GNSS fix ({fix.lat_deg}, {fix.lon_deg}, {fix.alt_m}) is off the globe"
    if not (0 < fix.sigma_h_m <= 1e4 and 0 < fix.sigma_v_m <= 1e4):
        return "GNSS fix sigmas must be positive"
    return None


class GnssReceiver:
    """A simulated receiver: a fix of the true position ``T_world_lidar`` (``world`` taken as ``enu``)."""

    def __init__(self, cfg: GnssConfig, stream: int = 0):
        self.cfg, self.stream = cfg, stream

    def fix(self, T_enu_lidar: np.ndarray, index: int) -> GnssFix | None:
        """The fix at scan ``index``, or None between fixes; the same scan always gets the same noise."""
        if index % self.cfg.every_frames:
            return None
        noise = np.random.default_rng([self.cfg.seed, self.stream, index]).normal(0.0, [self.cfg.sigma_h_m, self.cfg.sigma_h_m, self.cfg.sigma_v_m])
        return from_enu(T_enu_lidar[:3, 3] + noise, self.cfg.datum, self.cfg.sigma_h_m, self.cfg.sigma_v_m)
