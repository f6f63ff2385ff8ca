# Three robots on simulated KITTI-08. r1 drives back over r0's early streets (235 frames within 5 m); r2 meets r1 only briefly (14 frames): KITTI-08's last third has few revisits of the rest.
# Paths are relative to this file. Networked: dslam team configs/kitti08_3robots.yaml
name: kitti08_3robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: ../../shared/kitti_odometry_gt/08.txt
    calib: ../../shared/kitti_odometry_gt/08_calib.txt
    times: ../../shared/kitti_odometry_gt/08_times.txt
robots:
  - {name: r0, start: 0, stop: 1500}
  - {name: r1, start: 1600, stop: 2800}
  - {name: r2, start: 2800, stop: 4071}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
