# Two robots on simulated KITTI-00, whose second half revisits the first (616 frames of r1 within 5 m of r0). 08's calibration is used for the camera-to-LiDAR rotation: no calib file for 00 is shipped, and the simulation only needs the axes.
# Paths are relative to this file. Networked: dslam team configs/kitti00_2robots.yaml
name: kitti00_2robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: ../../shared/kitti_odometry_gt/00.txt
    calib: ../../shared/kitti_odometry_gt/08_calib.txt
    times: ../../shared/kitti_odometry_gt/00_times.txt
robots:
  - {name: r0, start: 0, stop: 2000}
  - {name: r1, start: 2100, stop: 4541}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
