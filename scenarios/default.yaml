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
  # K such that the operator's RMS force is about 20 N (§8.3.1): K A / sqrt(2) = 20 N with A = 0.1 m
  type: spring
  K: 283.0
