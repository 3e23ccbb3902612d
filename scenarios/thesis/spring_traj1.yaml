# Thesis §8.3.1, Fig. 8.30 and 8.32: spring environment, trajectory 1.
name: spring_traj1
description: >
  Virtual spring about the start point; hand on trajectory 1 (1 Hz, 0.1 m along z) after
  the §4.7 acceleration segment. K gives an operator RMS force of about 20 N: the hand
  contact K_T and the virtual spring K act in series, K_s = K K_T / (K + K_T), and
  K_s A / sqrt(2) = 20 N with A = 0.1 m gives K_s = 283 N/m, K = 330 N/m.
duration: 3.0
operator:
  trajectory: {type: traj1, ramp_duration: 0.2}
environment: {type: spring, K: 330.0}
