"""ICP refinement of a coarse inter-robot transform on the two robots' 2.5D submap points.

Each known cell of a height grid with an obstacle becomes a column of points from 0.5 m above the
ground up to its height (every ``column_step_m``, capped at ``column_cap_m``) at the cell centre, so walls
are vertical point planes. open3d's point-to-plane ICP aligns the query columns onto the target columns
from the coarse guess over shrinking correspondence distances; the result is projected to SE(2), since
heights above the local ground carry no absolute height.

Each scale stops after ``max_iterations`` or once, from one iteration to the next, the fitness (share of
query points matched) changes by less than ``min_change`` and the inlier RMSE by less than ``min_change``
metres (open3d's ``relative_fitness`` and ``relative_rmse``, which compare these absolute differences).
open3d's default, 1e-6, kept iterating on sub-millimetre steps: on 36 pairs of simulated KITTI-08
keyframes (``realism: kitti``, guesses 1.5 m and 3 degrees off) 1e-4 took the two scales from 38 to
26 ms with the same median error (0.083 m; 90th percentile 0.188 -> 0.189 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from pydantic import BaseModel, ConfigDict, Field

from dslam.grids.heightgrid import HeightGrid, heights_above_ground
from dslam.loops.se2 import from_xyyaw, planar, to_xyyaw


class IcpParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    distances_m: list[float] = Field(default_factory=lambda: [2.0, 0.75], min_length=1)
    max_iterations: int = Field(20, ge=1)
    min_change: float = Field(1e-4, ge=0, description="a scale stops once the fitness (a share) and the "
                              "inlier RMSE (m) each change by less than this from one iteration to the next")
    min_fitness: float = Field(0.5, ge=0, le=1, description="share of query points matched at the last scale")
    column_step_m: float = Field(1.0, gt=0)
    column_cap_m: float = Field(8.0, gt=0)
    min_height_m: float = Field(0.5, ge=0)


@dataclass
class IcpResult:
    xyyaw: np.ndarray  # refined pose of the query in the target frame
    fitness: float
    rmse: float
    converged: bool


def grid_points(grid: HeightGrid, p: IcpParams) -> np.ndarray:
    h = np.nan_to_num(grid.heights, nan=0.0)
    mask = h >= p.min_height_m
    centres = grid.centres()[mask]
    tops = np.minimum(h[mask], p.column_cap_m)
    levels = np.arange(p.min_height_m, p.column_cap_m + 1e-9, p.column_step_m)
    pts = [np.c_[centres[tops >= z], np.full((tops >= z).sum(), z)] for z in levels]
    pts.append(np.c_[centres, tops])
    return np.vstack(pts)


def _cloud(points: np.ndarray, normals: bool) -> o3d.geometry.PointCloud:
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals:
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5, max_nn=20))
    return pc


def target_points(grid: HeightGrid, cloud: np.ndarray | None, p: IcpParams = IcpParams()) -> np.ndarray:
    """ICP target points of an own keyframe (N, 3; keyframe frame, z above the local ground): its real
    points, obstacles only, when the cloud is at hand, else its grid columns."""
    if cloud is not None and grid.ground is not None:
        pts = heights_above_ground(grid, cloud)
        return pts[(pts[:, 2] >= p.min_height_m) & (pts[:, 2] <= p.column_cap_m)]
    return grid_points(grid, p)


def target_cloud(grid: HeightGrid, cloud: np.ndarray | None,
                 p: IcpParams = IcpParams()) -> o3d.geometry.PointCloud:
    """:func:`target_points` as an open3d cloud with normals, ready for :func:`refine`."""
    return as_target(target_points(grid, cloud, p))


def as_target(points: np.ndarray) -> o3d.geometry.PointCloud:
    return _cloud(np.asarray(points, np.float64), True)


def refine(query: HeightGrid, target: HeightGrid | o3d.geometry.PointCloud, guess_xyyaw: np.ndarray,
           p: IcpParams = IcpParams()) -> IcpResult:
    """Pose of the ``query`` grid's columns in the target's frame; ``target`` is a grid or a ready
    :func:`target_cloud`. Unquantised target points avoid the bias of aligning cell centres to cell
    centres."""
    src = grid_points(query, p)
    target_pc = (target if isinstance(target, o3d.geometry.PointCloud)
                 else _cloud(grid_points(target, p), True))
    if len(src) < 10 or len(target_pc.points) < 10:
        return IcpResult(np.asarray(guess_xyyaw, float), 0.0, np.inf, False)
    source = _cloud(src, False)
    T = from_xyyaw(guess_xyyaw)
    result = None
    for d in p.distances_m:
        result = o3d.pipelines.registration.registration_icp(
            source, target_pc, d, T,
            o3d.pipelines.registration.TransformationEstimationPointToPlane(),
            o3d.pipelines.registration.ICPConvergenceCriteria(relative_fitness=p.min_change,
                                                              relative_rmse=p.min_change,
                                                              max_iteration=p.max_iterations),
        )
        T = planar(np.asarray(result.transformation))
    return IcpResult(to_xyyaw(T), float(result.fitness), float(result.inlier_rmse),
                     result.fitness >= p.min_fitness)
