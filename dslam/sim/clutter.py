"""Street clutter at the lot fronts of a :class:`~dslam.sim.suburb.Suburb`.

A Poisson number per lot of ``*_per_km`` per km of lot frontage (each side of a street), none in front of
a driveway:

- **wheelie bins**, 240 l (EN 840: 0.58 x 0.74 x 1.07 m), in groups of ``bin_group`` side by side;
- **bicycles**: 28" wheels of 0.7 m, wheelbase 1.05 m, a 0.6 m handlebar at 1 m;
- **rows of bollards** at the kerb: ``bollards_per_row`` of 0.9-1.1 m, radius 0.05-0.1 m, 1.5 m apart;
- **benches**: seat at 0.4 m, 1.8 m long, backrest to 0.9 m;
- **letterboxes** on posts: 0.38 x 0.3 x 0.4 m at 1.0 m.

They draw from the suburb's random stream, in the order of :data:`CLUTTER`, stand on its ground
(:meth:`Suburb.ground_z`) and share one triangle block (:attr:`Suburb.clutter`). Nothing intrudes into
the driven corridor (the road up to the kerb). Frames: world frame (metres, z up).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dslam.sim.primitives import MeshBuilder
from dslam.sim.surfaces import Surface

if TYPE_CHECKING:
    from dslam.sim.suburb import Lot, Suburb

SINK_M = 0.2  # clutter stands this far into the ground: the height field is rough (verge_roughness_m)
CLUTTER = ("bins", "bicycles", "bollards", "benches", "mailboxes")


class Clutter:
    """The clutter of a suburb's lots, drawn from the suburb's random stream and meshed into ``items``;
    its counts go into the suburb's ``counts``. Call :meth:`add` for every lot."""

    def __init__(self, site: Suburb):
        self.site, self.p, self.rng = site, site.p, site.rng
        self.items = MeshBuilder()  # added to the city's mesh as one block by Suburb.finish()
        site.counts.update(dict.fromkeys(CLUTTER, 0))

    def add(self, lot: Lot) -> None:
        """The lot's clutter, a Poisson number of each kind for its frontage."""
        p = self.p
        rates = p.bins_per_km, p.bicycles_per_km, p.bollard_rows_per_km, p.benches_per_km, p.mailboxes_per_km
        for kind, per_km in zip(CLUTTER, rates):
            for _ in range(int(self.rng.poisson(per_km * lot.length / 1000.0))):
                u = self.site._u((-lot.length / 2, lot.length / 2))
                if lot.driveway is not None and abs(u - lot.driveway[0]) < lot.driveway[1] / 2 + 1.0:
                    continue
                self.site.counts[kind] += getattr(self, "_" + kind)(lot, lot.xy + lot.t * u)

    def _place(self, lot: Lot, at: np.ndarray, along, off, size: np.ndarray):
        """Centres ``at + t * along + n * off`` (K, 2) of boxes of ``size`` (K, 3) and their ground
        heights (K,), or None where one would stand in the corridor."""
        site = self.site
        c = at + np.asarray(along, float)[:, None] * lot.t + np.asarray(off, float)[..., None] * lot.n
        fp = np.vstack([site.outline(ci, lot.t, lot.n, s[0], s[1], ends=False) for ci, s in zip(c, size)])
        return (c, site.ground_z(c)) if site._clear(fp, site.road.params.half_width_m + 0.1) else None

    def _bins(self, lot: Lot, at: np.ndarray) -> int:
        g = int(self.rng.integers(self.p.bin_group[0], self.p.bin_group[1] + 1))
        size = np.tile([0.58, 0.74, 1.07 + SINK_M], (g, 1))
        if (cz := self._place(lot, at, (np.arange(g) - (g - 1) / 2) * 0.65, lot.back - 0.45, size)) is None:
            return 0
        # grey plastic with coloured lids: no kind of their own, FENCE's 40 % is near enough
        self.items.boxes(cz[0], cz[1] - SINK_M, size, lot.yaw, Surface.FENCE)
        return g

    def _bicycles(self, lot: Lot, at: np.ndarray) -> int:
        along = [-0.53, 0.53, 0.0, 0.45]  # rear and front wheel, frame with saddle, handlebar
        size = np.array([[0.7, 0.04, 0.7], [0.7, 0.04, 0.7], [1.0, 0.05, 0.35], [0.05, 0.6, 0.05]])
        if (cz := self._place(lot, at, along, lot.back - 0.35, size)) is None:
            return 0
        self.items.boxes(cz[0], cz[1] + np.array([-0.05, -0.05, 0.5, 0.95]), size, lot.yaw, Surface.POLE)
        return 1

    def _bollards(self, lot: Lot, at: np.ndarray) -> int:
        g = int(self.rng.integers(self.p.bollards_per_row[0], self.p.bollards_per_row[1] + 1))
        r, h = self.site._u((0.05, 0.1)), self.site._u((0.9, 1.1))
        size = np.tile([2 * r, 2 * r, h], (g, 1))
        if (cz := self._place(lot, at, (np.arange(g) - (g - 1) / 2) * 1.5, lot.kerb + 0.35, size)) is None:
            return 0
        self.items.cylinders(cz[0], cz[1] - SINK_M, np.full(g, r), np.full(g, h + SINK_M), Surface.POLE)
        return g

    def _benches(self, lot: Lot, at: np.ndarray) -> int:
        along, off = [0.0, 0.0, -0.8, 0.8], lot.back - 0.5 + np.array([0.0, 0.22, 0.0, 0.0])  # seat back legs
        size = np.array([[1.8, 0.45, 0.06], [1.8, 0.06, 0.4]] + [[0.06, 0.45, 0.4 + SINK_M]] * 2)
        if (cz := self._place(lot, at, along, off, size)) is None:
            return 0
        self.items.boxes(cz[0], cz[1] + np.array([0.4, 0.5, -SINK_M, -SINK_M]), size, lot.yaw, Surface.FENCE)
        return 1

    def _mailboxes(self, lot: Lot, at: np.ndarray) -> int:
        if (cz := self._place(lot, at, [0.0], lot.back - 0.2, np.array([[0.38, 0.3, 1.4]]))) is None:
            return 0
        self.items.cylinders(cz[0], cz[1] - SINK_M, [0.04], [1.0 + SINK_M], Surface.POLE)
        self.items.boxes(cz[0], cz[1] + 1.0, np.array([[0.38, 0.3, 0.4]]), lot.yaw, Surface.POLE)
        return 1
