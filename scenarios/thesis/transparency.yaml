# Thesis §8.3.4, Fig. 8.40: transparency, Z_d = 0.
name: transparency
description: >
  No virtual environment (Z_d = 0, F_d = 0): the force the operator feels is what is left
  of the device's inertia, friction and gravity. §8.3.4 does not say which trajectory was
  used; trajectory 1 (the largest motion) is taken.
duration: 3.0
operator:
  trajectory: {type: traj1, ramp_duration: 0.2}
environment: {type: none}
