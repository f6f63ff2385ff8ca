# The short KITTI-08 windows (as kitti08_quick.yaml) for the networked fault measurement:
#   dslam team configs/kitti08_quick_faults.yaml --out results/faults
# 30 % of every message lost on both robots' links, and r0's link down for 60 s (from 5 s to 65 s of
# data time, longer than the run: it comes back while the robots linger for 60 s). Paths relative to this file.
name: kitti08_quick_faults
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: ../../shared/kitti_odometry_gt/08.txt
    calib: ../../shared/kitti_odometry_gt/08_calib.txt
    times: ../../shared/kitti_odometry_gt/08_times.txt
robots:
  - {name: r0, start: 0, stop: 400}
  - {name: r1, start: 1600, stop: 1900}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
comm:
  net: {pace: realtime, speed: 1.0, linger_s: 60.0}
  zenoh:
    link: {drop_probability: 0.3}
    links:
      r0: {drop_probability: 0.3, outages: [[5.0, 65.0]]}
