# The README's main job: a virtual spring felt along trajectory 1 (§8.3.1).
name: default
description: >
  Spring environment (Z_d = K/s about the start point) with the operator's hand on
  trajectory 1 of §8.3 (1 Hz, 0.1 m sine along z), baseline impedance controller at 1 kHz.
duration: 3.0
seed: 0
operator:
  K_T: 2000.0
  R_T: 20.0
  trajectory: {type: traj1, ramp_duration: 0.2}
environment:
  # K such that the operator's RMS force is about 20 N (§8.3.1): K and the contact K_T act in
  # series, K K_T / (K + K_T) = 20 sqrt(2) / 0.1 = 283 N/m gives K = 330 N/m
  type: spring
  K: 330.0
