# The short KITTI-08 windows for quick runs and tests: about 235 frames of r1 lie within 5 m of r0.
name: kitti08_quick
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
