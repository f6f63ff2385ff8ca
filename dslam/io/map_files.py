"""Map exports: point clouds as PLY and PCD (open3d), the height map as a coloured PNG, and a 2D
occupancy grid in the ROS ``map_server`` format (a PGM image and its YAML) that navigation stacks load.

ROS map_server conventions (``negate: 0``): a pixel's occupancy probability is (255 - value) / 255;
above ``occupied_thresh`` it is occupied, below ``free_thresh`` free, else unknown. We write 0 for
occupied, 254 for free and 205 for unknown, the values ``map_saver`` writes. Row 0 of the image is the
top of the map (largest y); ``origin`` is the pose of the lower-left pixel's corner, [x, y, yaw].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from dslam.core.errors import DataError

OCCUPIED, FREE, UNKNOWN = 0, 254, 205


def write_cloud(path: str | Path, points: np.ndarray) -> Path:
    """PLY or PCD by the file's suffix."""
    path = Path(path)
    if path.suffix.lower() not in (".ply", ".pcd"):
        raise DataError(f"{path}: a point cloud is written as .ply or .pcd")
    path.parent.mkdir(parents=True, exist_ok=True)
    import open3d as o3d  # here: a second of import that reading a grid map does not need

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    if not o3d.io.write_point_cloud(str(path), pc):
        raise DataError(f"{path}: open3d could not write the cloud")
    return path


def read_cloud(path: str | Path) -> np.ndarray:
    """Points (N, 3) float64 of a PLY or PCD file (open3d); a missing or unreadable file is a DataError."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"point cloud {path} does not exist")
    import open3d as o3d

    pc = o3d.io.read_point_cloud(str(path))
    return np.asarray(pc.points, np.float64)


def write_height_png(path: str | Path, heights: np.ndarray, cell_m: float, title: str = "") -> Path:
    """Top view of a height raster (rows along y, NaN unknown) coloured by height above ground."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = heights.shape
    fig, ax = plt.subplots(figsize=(max(4, w / 100), max(4, h / 100)))
    im = ax.imshow(np.ma.masked_invalid(heights), origin="lower", cmap="viridis", vmin=0, vmax=8,
                   extent=(0, w * cell_m, 0, h * cell_m))
    fig.colorbar(im, ax=ax, label="height above ground [m]")
    ax.set(title=title, xlabel="x [m]", ylabel="y [m]")
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


@dataclass
class OccupancyGrid:
    """values (H, W) uint8 in ROS order (row 0 at the top); resolution m/pixel; origin [x, y, yaw]."""

    values: np.ndarray
    resolution: float
    origin: tuple[float, float, float]


def occupancy_from_raster(heights: np.ndarray, free: np.ndarray, cell_m: float, origin_xy,
                          obstacle_m: float = 0.3) -> OccupancyGrid:
    """Raster with rows along +y (row 0 at the smallest y) to a ROS grid (row 0 at the top)."""
    v = np.full(heights.shape, UNKNOWN, np.uint8)
    v[free] = FREE
    v[np.nan_to_num(heights, nan=-1.0) >= obstacle_m] = OCCUPIED
    return OccupancyGrid(v[::-1].copy(), float(cell_m), (float(origin_xy[0]), float(origin_xy[1]), 0.0))


def write_ros_map(stem: str | Path, grid: OccupancyGrid) -> tuple[Path, Path]:
    """``stem.pgm`` (binary P5) and ``stem.yaml``."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    pgm, yml = stem.with_suffix(".pgm"), stem.with_suffix(".yaml")
    h, w = grid.values.shape
    pgm.write_bytes(f"P5\n# dslam\n{w} {h}\n255\n".encode() + grid.values.tobytes())
    meta = {"image": pgm.name, "resolution": grid.resolution, "origin": list(grid.origin), "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}
    yml.write_text(yaml.safe_dump(meta, sort_keys=False))
    return pgm, yml


def _pgm_tokens(data: bytes, count: int) -> tuple[list[bytes], int]:
    tokens, i = [], 0
    while len(tokens) < count:
        while i < len(data) and data[i : i + 1].isspace():
            i += 1
        if data[i : i + 1] == b"#":
            while i < len(data) and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        j = i
        while j < len(data) and not data[j : j + 1].isspace():
            j += 1
        if j == i:
            raise DataError("PGM header ends early")
        tokens.append(data[i:j])
        i = j
    return tokens, i + 1  # one whitespace byte after the header


def read_ros_map(yaml_path: str | Path) -> OccupancyGrid:
    """Read a map_server pair back (binary P5, 8 bit); errors name the file and the problem."""
    yaml_path = Path(yaml_path)
    try:
        meta = yaml.safe_load(yaml_path.read_text())
        pgm = yaml_path.parent / meta["image"]
        data = pgm.read_bytes()
        (magic, w, h, maxval), start = _pgm_tokens(data, 4)
    except (OSError, KeyError, TypeError, yaml.YAMLError) as e:
        raise DataError(f"{yaml_path}: not a readable map_server map ({e})") from e
    if magic != b"P5" or int(maxval) != 255:
        raise DataError(f"{pgm}: only binary 8-bit PGM (P5, maxval 255) is supported")
    w, h = int(w), int(h)
    body = data[start : start + w * h]
    if len(body) != w * h:
        raise DataError(f"{pgm}: truncated, {len(body)} of {w * h} pixels")
    values = np.frombuffer(body, np.uint8).reshape(h, w).copy()
    return OccupancyGrid(values, float(meta["resolution"]), tuple(float(x) for x in meta["origin"]))
