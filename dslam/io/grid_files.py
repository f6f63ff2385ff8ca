"""2D occupancy grids on disk, as :class:`dslam.merge.grid.OccupancyGrid`.

- Text grids (``../shared/grid_maps``): one map row per line, cells separated by spaces, 0 = occupied,
  127 = unknown, 255 = free.
- ROS ``map_server`` pairs (PGM + YAML, :mod:`dslam.io.map_files`): trinary interpretation with the
  YAML's thresholds and ``negate`` flag.
- The merged map is written as a PNG (free white, occupied black, unknown grey, conflict red).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dslam.core.errors import DataError
from dslam.io.map_files import read_ros_map
from dslam.merge.grid import Cell, OccupancyGrid

TEXT_OCCUPIED, TEXT_UNKNOWN, TEXT_FREE = 0, 127, 255


def read_text_grid(path: str | Path, resolution_m: float = 0.05) -> OccupancyGrid:
    path = Path(path)
    try:
        rows = [line.split() for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(f"{path}: cannot read the grid ({e})") from e
    if not rows:
        raise DataError(f"{path}: the grid file is empty")
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise DataError(f"{path}: rows have different lengths {sorted(widths)[:5]}; the file is malformed")
    try:
        v = np.array(rows, dtype=np.int64)
    except ValueError as e:
        raise DataError(f"{path}: a cell is not an integer ({e})") from e
    bad = ~np.isin(v, (TEXT_OCCUPIED, TEXT_UNKNOWN, TEXT_FREE))
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise DataError(f"{path}: cell ({r}, {c}) is {v[r, c]}; expected 0, 127 or 255")
    cells = np.select([v == TEXT_OCCUPIED, v == TEXT_FREE], [Cell.OCCUPIED, Cell.FREE], Cell.UNKNOWN)
    return OccupancyGrid(cells.astype(np.int8), resolution_m)


def read_ros_grid(yaml_path: str | Path) -> OccupancyGrid:
    """A map_server pair; row 0 of the image (the top) becomes the last row (y grows upwards)."""
    import yaml

    g = read_ros_map(yaml_path)
    meta = yaml.safe_load(Path(yaml_path).read_text())
    p = g.values.astype(float) / 255.0
    occ_p = p if meta.get("negate", 0) else 1.0 - p
    cells = np.select([occ_p > float(meta.get("occupied_thresh", 0.65)),
                       occ_p < float(meta.get("free_thresh", 0.196))],
                      [Cell.OCCUPIED, Cell.FREE], Cell.UNKNOWN)
    return OccupancyGrid(cells[::-1].astype(np.int8).copy(), g.resolution)


def read_grid(path: str | Path, resolution_m: float = 0.05) -> OccupancyGrid:
    """By suffix: ``.yaml`` is a map_server pair, anything else a text grid."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such file")
    return (read_ros_grid(path) if path.suffix.lower() in (".yaml", ".yml")
            else read_text_grid(path, resolution_m))


def write_rgb_png(path: str | Path, rgb: np.ndarray) -> Path:
    """An (H, W, 3) image, floats in [0, 1] or uint8, row 0 at the bottom (y up), as an 8-bit PNG."""
    from PIL import Image  # Pillow: a fraction of matplotlib's import and write time

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    img = np.asarray(rgb)[::-1]
    if img.dtype != np.uint8:
        img = np.round(np.clip(img, 0.0, 1.0) * 255).astype(np.uint8)
    Image.fromarray(np.ascontiguousarray(img[..., :3]), "RGB").save(path)
    return path
