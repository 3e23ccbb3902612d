# Thesis §8.3.1, Fig. 8.31 and 8.33: spring environment, trajectory 2.
name: spring_traj2
description: >
  Virtual spring about the start point; hand on trajectory 2 (5 Hz, 0.01 m along z; §8.3
  gives 5 Hz, §4.7 10 Hz: the controller chapter is followed). K gives an operator RMS
  force of about 20 N: K A / sqrt(2) = 20 N with A = 0.01 m.
duration: 2.0
operator:
  trajectory: {type: traj2, ramp_duration: 0.2}
environment: {type: spring, K: 2828.0}
