# The 1-DOF rig rendering a spring (Z_d = K/s) to an operator's hand: the reference case of
# the rendered impedance (haptic-sim impedance), checked against the closed form
# Z = m s + b + K (1 - e^{-sT})/(sT) H_i(s)/s + the back-EMF's damping
# (tests/test_impedance.py). The rig and its textbook loop as in wall.yaml (ZOH only, fast
# current loop); the spring is anchored at the start point, and the hand (K_T, R_T of eq. 8.6)
# holds the knob there. R_T = 50 N s/m damps the hand-knob contact (time constant
# 2 m / (b + R_T) = 23 ms), so that the start-up is over well within the impedance runs'
# settling time; the rendered impedance does not depend on the hand.
name: one_dof_spring
description: Sampled virtual spring (ZOH only, fast current loop) on the 1-DOF rig, held by the hand.
duration: 1.0
device: {type: one_dof}
rates:
  Tc: 0.001
  dt: 0.0001
actuators:
  amplifier_time_constant_s: 2.0e-6
  kollmorgen_1214: {current_bandwidth_hz: 20000.0}
operator:
  K_T: 2000.0
  R_T: 50.0
  trajectory: {type: hold}
environment: {type: spring, K: 1000.0}
controller: {type: virtual_wall}
logging: {rrd: false}
