"""Small synthetic factories shared by the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dslam.core.geometry import inv, make_T, rot_z, se2_to_T
from dslam.datasets import kitti_format as kf
from dslam.grids.synthetic import box_scene, grid_seen_from  # noqa: F401  (the tests use them from here)
from dslam.sim.params import SensorParams, TrafficParams, WorldParams
from dslam.sim.realism import KITTI_WORLD
from dslam.sim.routes import RouteParams, procedural_route

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
KITTI_GT = SHARED / "kitti_odometry_gt"

TINY_ROUTE = RouteParams(block_m=50.0, waypoints=[(0, 0), (2, 0), (2, 1), (0, 1), (0, 0), (1, 0), (1, 1)])
TINY_SENSOR = SensorParams(beams=32, azimuth_steps=1024)
TINY_WORLD = WorldParams(ground_radius_m=50.0)
SUBURB_WORLD = TINY_WORLD.model_copy(update=KITTI_WORLD)  # the kitti preset's suburb, on the tiny area


def tiny_route() -> tuple[np.ndarray, np.ndarray]:
    return procedural_route(TINY_ROUTE)


def tiny_sim(traffic: bool = True, sensor: SensorParams = TINY_SENSOR, **traffic_kw):
    from dslam.datasets.sim import SimDataset

    T, t = tiny_route()
    return SimDataset(T, t, TINY_WORLD, TrafficParams(**traffic_kw), sensor, traffic_enabled=traffic)


def straight_trajectory(n: int = 50, step: float = 1.0, yaw: float = 0.0, z: float = 1.73) -> np.ndarray:
    """LiDAR poses along a straight line (x forward) at constant height."""
    return np.array([make_T(rot_z(yaw), np.array([i * step * np.cos(yaw), i * step * np.sin(yaw), z]))
                     for i in range(n)])


def loop_trajectory(n: int = 400, radius: float = 40.0, laps: float = 2.0) -> np.ndarray:
    """Poses driving ``laps`` times around a circle (counter-clockwise), heading along the tangent."""
    a = np.linspace(0.0, 2 * np.pi * laps, n, endpoint=False)
    return np.array([make_T(rot_z(ai + np.pi / 2), np.array([radius * np.cos(ai), radius * np.sin(ai), 1.73]))
                     for ai in a])


def write_sequence(folder: Path, n: int = 5, points: int = 200, seed: int = 0,
                   Tr: np.ndarray | None = None) -> Path:
    """A KITTI-layout sequence folder with random scans, identity-ish poses, times and calib."""
    rng = np.random.default_rng(seed)
    (folder / "velodyne").mkdir(parents=True, exist_ok=True)
    for i in range(n):
        kf.write_bin(folder / "velodyne" / f"{i:06d}.bin", rng.uniform(-20, 20, (points, 3)))
    Tr = np.eye(4) if Tr is None else Tr
    tr = " ".join(f"{v:.9e}" for v in Tr[:3, :4].ravel())
    (folder / "calib.txt").write_text(f"P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: {tr}\n")
    kf.write_times(folder / "times.txt", np.arange(n) * 0.1)
    kf.write_poses(folder / "poses.txt", straight_trajectory(n, 0.5))
    return folder


# -- pose graphs -----------------------------------------------------------------------------------
def two_robot_graph(n=30):
    """Own keyframes along a gentle arc; a peer driving back, its frame rotated and shifted."""
    own = [make_T(rot_z(0.02 * k), np.array([4.0 * k, 0.1 * k * k / 10, 0.0])) for k in range(n)]
    T_frames = se2_to_T(15.0, -8.0, 0.9)  # the peer's odometry frame in ours (unknown to the robot)
    peer_world = [se2_to_T(4.0 * (n - 1 - k), 3.0, np.pi) for k in range(n)]
    peer_odom = [inv(T_frames) @ P for P in peer_world]
    return own, T_frames, peer_world, peer_odom


def drifting(poses, yaw_per_step=0.002):
    """Odometry with a small yaw drift per step (in the first pose's frame)."""
    out = [poses[0]]
    for a, b in zip(poses[:-1], poses[1:]):
        out.append(out[-1] @ (inv(a) @ b) @ make_T(rot_z(yaw_per_step)))
    return out


# -- scanned synthetic scenes ------------------------------------------------------------------------
def box_mesh(centre, size):
    """open3d triangle mesh of an axis-aligned box (centre (3,), size (3,), metres)."""
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_box(*size)
    m.translate(np.asarray(centre, float) - np.asarray(size, float) / 2)
    return m


def scan_meshes(static: list, dynamic: list, T_world_sensor: np.ndarray, beams: int = 64, azimuths: int = 900,
                fov=(-24.8, 2.0), max_range: float = 80.0):
    """Ray-cast a spinning LiDAR at ``T_world_sensor`` into open3d meshes: points (N, 3, sensor frame)
    and labels (1 where the hit is on a ``dynamic`` mesh)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    ids = [scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(m)) for m in static]
    dyn = {scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(m)) for m in dynamic}
    el = np.radians(np.linspace(fov[0], fov[1], beams))
    az = np.radians(np.arange(azimuths) * 360.0 / azimuths)
    E, A = np.meshgrid(el, az, indexing="ij")
    d_local = np.c_[(np.cos(E) * np.cos(A)).ravel(), (np.cos(E) * np.sin(A)).ravel(), np.sin(E).ravel()]
    d = d_local @ T_world_sensor[:3, :3].T
    o = np.broadcast_to(T_world_sensor[:3, 3], d.shape)
    hit = scene.cast_rays(o3d.core.Tensor(np.c_[o, d].astype(np.float32)))
    t, gid = hit["t_hit"].numpy(), hit["geometry_ids"].numpy()
    ok = np.isfinite(t) & (t < max_range)
    del ids
    return d_local[ok] * t[ok, None], np.isin(gid[ok], list(dyn)).astype(np.uint8)


def wall_at(x: float) -> np.ndarray:
    """Points of a wall across the +x axis at ``x`` metres: 10 m wide (y), 2 m high (z about 0)."""
    return np.array([[x, y, z] for y in np.linspace(-5, 5, 200) for z in np.linspace(-1, 1, 40)])


def street_scene():
    """Ground (z = -1.73 below the sensor's start), a wall along the street, a pole."""
    return [box_mesh((0, 0, -1.83), (200, 200, 0.2)), box_mesh((0, 12, 2.0), (120, 0.5, 8.0)),
            box_mesh((10, -6, 0.0), (0.3, 0.3, 3.5))]


# -- occupancy grids ---------------------------------------------------------------------------------
def room_grid(h: int = 120, w: int = 160, seed: int = 0, rooms: int = 7):
    """A synthetic floor plan: free space inside an outer wall, with random room walls and pillars."""
    from dslam.merge.grid import Cell, OccupancyGrid

    rng = np.random.default_rng(seed)
    cells = np.full((h, w), Cell.UNKNOWN, np.int8)
    cells[5 : h - 5, 5 : w - 5] = Cell.FREE
    cells[5, 5 : w - 5] = cells[h - 6, 5 : w - 5] = Cell.OCCUPIED
    cells[5 : h - 5, 5] = cells[5 : h - 5, w - 6] = Cell.OCCUPIED
    for _ in range(rooms):
        r0, c0 = rng.integers(10, h - 40), rng.integers(10, w - 50)
        rh, rw = rng.integers(15, 35), rng.integers(20, 45)
        cells[r0, c0 : c0 + rw] = cells[r0 + rh, c0 : c0 + rw] = Cell.OCCUPIED
        cells[r0 : r0 + rh, c0] = Cell.OCCUPIED
        cells[r0 : r0 + rh // 2, c0 + rw] = Cell.OCCUPIED  # a door gap
    for r, c in zip(rng.integers(10, h - 10, 6), rng.integers(10, w - 10, 6)):
        cells[r : r + 3, c : c + 3] = Cell.OCCUPIED
    return OccupancyGrid(cells, 0.05)


def moved_grid(g, T):
    """``g`` turned and shifted so that placing the result by T (centre convention) lays it back on g."""
    from dslam.merge.grid import MapTransform, warp

    c, s = np.cos(T.theta), np.sin(T.theta)
    t = -np.array([[c, s], [-s, c]]) @ np.array([T.dx, T.dy])
    return warp(g, MapTransform(float(t[0]), float(t[1]), -T.theta), g.shape, g.centre)


def circle_keyframes(n: int = 90, radius: float = 40.0, step_m: float = 4.0, z: float = 0.0) -> list:
    """Keyframe poses ``step_m`` apart driving counter-clockwise round a circle, past the start (a revisit
    of its own path)."""
    return [make_T(rot_z(a + np.pi / 2), np.array([radius * np.cos(a), radius * np.sin(a), z]))
            for a in np.arange(n) * step_m / radius]


# -- bags --------------------------------------------------------------------------------------------
def pointcloud2(typestore, points: np.ndarray, t: float, ros1: bool = False):
    """A ``sensor_msgs/PointCloud2`` of float32 x, y, z points, stamped ``t`` (s)."""
    T = typestore.types
    fields = [T["sensor_msgs/msg/PointField"](name=n, offset=4 * k, datatype=7, count=1)
              for k, n in enumerate("xyz")]
    stamp = T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t % 1) * 1e9)))
    header = (T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="velodyne") if ros1
              else T["std_msgs/msg/Header"](stamp=stamp, frame_id="velodyne"))
    data = np.frombuffer(np.ascontiguousarray(points, np.float32).tobytes(), np.uint8)
    return T["sensor_msgs/msg/PointCloud2"](header=header, height=1, width=len(points), fields=fields,
                                            is_bigendian=False, point_step=12, row_step=12 * len(points),
                                            data=data, is_dense=True)


def write_bag(path: Path, scans: list[np.ndarray], times, kind: str = "ros2",
              topic: str = "/velodyne_points", extra_topic: str | None = None) -> Path:
    """A bag of ``scans`` on ``topic`` (and the same on ``extra_topic``): ``kind`` ``ros2`` (a rosbag2
    folder, sqlite3), ``ros1`` (a ``.bag`` file) or ``mcap`` (a rosbag2 folder with MCAP storage; the
    ``.mcap`` file in it is returned). Written with rosbags."""
    from rosbags.typesys import Stores, get_typestore

    ros1 = kind == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    msgtype = "sensor_msgs/msg/PointCloud2"
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer(path, version=9, storage_plugin=plugin)
    with writer:
        conns = [writer.add_connection(t, msgtype, typestore=ts) for t in (topic, extra_topic) if t]
        for pts, t in zip(scans, times):
            msg = pointcloud2(ts, pts, float(t), ros1)
            raw = ts.serialize_ros1(msg, msgtype) if ros1 else ts.serialize_cdr(msg, msgtype)
            for c in conns:
                writer.write(c, int(round(float(t) * 1e9)), raw)
    return next(Path(path).glob("*.mcap")) if kind == "mcap" else Path(path)


def tilted_pose(x, y, z, roll, pitch, yaw) -> np.ndarray:
    """4x4 pose: position (m), then yaw about z, pitch about y, roll about x (rad), applied in that order."""

    def turn(axis, a):
        c, s = np.cos(a), np.sin(a)
        i, j = [k for k in range(3) if k != axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    return make_T(turn(2, yaw) @ turn(1, pitch) @ turn(0, roll), np.array([x, y, z], float))


def ground_seen_from(T_world_sensor, slope=(0.04, -0.02), offset=0.3):
    """The world's ground z = slope . (x, y) + offset (m) in the sensor's frame: (unit normal, the sensor's
    height over it)."""
    n_w = np.array([-slope[0], -slope[1], 1.0])
    n_w /= np.linalg.norm(n_w)
    d_w = -offset * n_w[2]  # n_w . p + d_w = 0 on the ground
    return T_world_sensor[:3, :3].T @ n_w, float(n_w @ T_world_sensor[:3, 3] + d_w)


def ground_scan(T_world_sensor, slope=(0.04, -0.02), offset=0.3, n=4000, seed=0) -> np.ndarray:
    """Returns (sensor frame) of that sloped ground within 25 m of the sensor, 1 cm of noise, and a box's
    sides 4-6 m ahead as clutter."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-25, 25, (n, 2)) + T_world_sensor[:2, 3]
    ground = np.c_[xy, xy @ np.asarray(slope) + offset + rng.normal(0, 0.01, n)]
    box = np.c_[rng.uniform(4, 6, 300), rng.uniform(-1, 1, 300), rng.uniform(0.3, 1.5, 300)]
    box[:, :2] += T_world_sensor[:2, 3]
    box[:, 2] += offset
    world = np.r_[ground, box]
    return (inv(T_world_sensor) @ np.c_[world, np.ones(len(world))].T).T[:, :3]


def tiny_gt_folder(folder: Path, sequences=("08",), frames: int = 40) -> Path:
    """A ``kitti_odometry_gt``-like folder of the tiny route's first ``frames`` poses under each sequence
    name, with 08's calibration (identity): what the realism experiments read."""
    folder.mkdir(parents=True, exist_ok=True)
    poses, times = tiny_route()
    for seq in sequences:
        kf.write_poses(folder / f"{seq}.txt", poses[:frames])
        kf.write_times(folder / f"{seq}_times.txt", times[:frames])
    (folder / "08_calib.txt").write_text("Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n")
    return folder


def car_past_a_parked_one():
    """(points, own flags, free votes, occupied votes): a car (60 points, flagged, seen free) touching a
    parked one (400, seen occupied), and a crown (400 leaves seen occupied) with 18 flagged leaves on a
    1 m lattice at 0.5 m voxels' centres, so that they touch one another at 1 m voxels but not at 0.5 m."""
    rng = np.random.default_rng(3)
    parked = rng.uniform(-0.5, 0.5, (400, 3)) + (0, 0, 0.8)
    car = rng.uniform(-0.5, 0.5, (60, 3)) + (0.9, 0, 0.8)
    crown = np.random.default_rng(4).uniform((19.5, -0.5, 4.5), (22.5, 2.5, 6.5), (400, 3))
    lattice = np.array([(20.25 + a, 0.25 + b, 5.25 + c)
                        for a in range(3) for b in range(3) for c in range(2)])
    pts = np.vstack([parked, car, crown, lattice])
    flags = np.r_[np.zeros(400, bool), np.ones(60, bool), np.zeros(400, bool), np.ones(18, bool)]
    free = np.where(flags, 3, 0).astype(np.int32)
    return pts, flags, free, np.where(flags, 0, 3).astype(np.int32)
