# Two robots on simulated scans along the real KITTI-08 trajectory (the main experiment).
# Paths are relative to this file. r1's first 250 frames drive back over r0's frames 76-252 in the
# opposite direction; the gap 1500-1600 keeps r0's last scans from touching r1's first ones.
name: kitti08_2robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: ../../shared/kitti_odometry_gt/08.txt
    calib: ../../shared/kitti_odometry_gt/08_calib.txt
    times: ../../shared/kitti_odometry_gt/08_times.txt
robots:
  - {name: r0, start: 0, stop: 1500}
  - {name: r1, start: 1600, stop: 4071}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
