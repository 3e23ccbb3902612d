# Thesis §8.3.3, Fig. 8.36-8.37: obstacle approached at 0.05 m/s.
name: obstacle_traj3_v005
description: >
  Obstacle plane 30 mm above the start point (normal -z, free space below): the desired
  force rises from 0 to F_max = 40 N over the last 20 mm (2 N/mm) and stays there. The
  hand rises 0.05 m on the cycloid of trajectory 3 in 1.0 s (mean 0.05 m/s) and holds:
  with K_T = 2000 N/m it presses the end-effector to the plane, where F_d = 40 N.
duration: 2.5
operator:
  trajectory: {type: traj3, displacement: 0.05, rise_time: 1.0}
environment: {type: obstacle, point: [0.0, 0.0, 0.541], normal: [0.0, 0.0, -1.0], F_max: 40.0, stiffness: 2000.0}
