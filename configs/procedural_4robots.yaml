# 4 robots on the procedural grid-city route of procedural_2robots.yaml (no data needed): robot k drives
# frames [502k, 502k + 800), so each shares 298 frames (30 s) of street with the next and meets the others only
# through that chain (and where the route comes back to its streets). experiments/scaling.py runs it.
name: procedural_4robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: procedural
robots:
  - {name: r0, start: 0, stop: 800}
  - {name: r1, start: 502, stop: 1302}
  - {name: r2, start: 1004, stop: 1804}
  - {name: r3, start: 1506, stop: 2306}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
