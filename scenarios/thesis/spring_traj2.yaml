# Thesis §8.3.1, Fig. 8.31 and 8.33: spring environment, trajectory 2.
name: spring_traj2
description: >
  Virtual spring about the start point; hand on trajectory 2 (5 Hz, 0.01 m along z; §8.3
  gives 5 Hz, §4.7 10 Hz: the controller chapter is followed). An operator RMS force of
  about 20 N needs a series stiffness K_s = K K_T / (K + K_T) = 20 sqrt(2) / 0.01 =
  2828 N/m, more than the default hand contact (2000 N/m) allows: at 5 Hz the grip is
  taken firmer, K_T = 10000 N/m (R_T = 45 N s/m, the same damping ratio), and K = 3944 N/m.
duration: 2.0
operator:
  K_T: 10000.0
  R_T: 45.0
  trajectory: {type: traj2, ramp_duration: 0.2}
environment: {type: spring, K: 3944.0}
