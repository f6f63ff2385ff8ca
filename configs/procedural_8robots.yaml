# 8 robots on the procedural grid-city route of procedural_2robots.yaml (no data needed): robot k drives
# frames [265k, 265k + 450), so each shares 185 frames (18 s) of street with the next and meets the others only
# through that chain (and where the route comes back to its streets). experiments/scaling.py runs it.
name: procedural_8robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: procedural
robots:
  - {name: r0, start: 0, stop: 450}
  - {name: r1, start: 265, stop: 715}
  - {name: r2, start: 530, stop: 980}
  - {name: r3, start: 795, stop: 1245}
  - {name: r4, start: 1060, stop: 1510}
  - {name: r5, start: 1325, stop: 1775}
  - {name: r6, start: 1590, stop: 2040}
  - {name: r7, start: 1855, stop: 2305}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
