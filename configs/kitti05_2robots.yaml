# Two robots on simulated KITTI-05 (339 frames of r1 within 5 m of r0). 08's calibration gives the camera-to-LiDAR axes, as for 00.
# Paths are relative to this file. Networked: dslam team configs/kitti05_2robots.yaml
name: kitti05_2robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: ../../shared/kitti_odometry_gt/05.txt
    calib: ../../shared/kitti_odometry_gt/08_calib.txt
    times: ../../shared/kitti_odometry_gt/05_times.txt
robots:
  - {name: r0, start: 0, stop: 1300}
  - {name: r1, start: 1400, stop: 2761}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
