# Two robots on a procedural grid-city route (no data needed). The route loops through 3 x 2 blocks;
# r1 drives streets x=3 and y=0 again in the opposite direction to r0, and y=2 in the same direction.
name: procedural_2robots
dataset:
  kind: sim
  sim:
    realism: kitti  # the HDL-64E and the suburb as they are (dslam.sim.realism); ideal: the bare world
    trajectory: procedural
robots:
  - {name: r0, start: 0, stop: 1150}
  - {name: r1, start: 1200, stop: 2307}
odometry:
  data: {max_range: 100.0, min_range: 0.0, deskew: false}
  mapping: {voxel_size: 1.0, max_points_per_voxel: 20}
