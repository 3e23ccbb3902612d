# The 1-DOF reference case of the Z-width (docs/architecture.md "Performance notes"):
# the textbook sampled virtual wall on a damped mass, checked against
# haptic_sim/batch/zwidth/theory.py.
#
#   haptic-sim zwidth scenarios/one_dof/wall.yaml --out out/zwidth/one_dof
#
# Textbook set-up (Colgate & Schenkel 1997; Gil, Avello, Rubio & Florez 2004):
# - ZOH only: the force computed at t = k Tc is applied from k Tc (no D/A or computation
#   delay), velocity by backward difference (controller virtual_wall);
# - the current loop much faster than the sample rate: 20 kHz closed-loop bandwidth with a
#   2 us amplifier (tau_v = 250 us of the thesis would cap it near 640 Hz), so the motor
#   torque follows i_ref within a few percent of one physics step;
# - m = 0.598 kg, b = 2 N s/m, Tc = 1 ms (models/one_dof/README.md): b Tc / m = 0.0033, the
#   small-T regime where K_max = 2 b / Tc = 4000 N/m at B = 0.
# Nobody holds the handle: the carriage's weight (0.4 kg x 9.81 = 3.9 N) presses it onto
# the wall, a floor through its start point x = 0, from t = 0.
# Variants beside this file: wall_delay.yaml (one sample of computation delay),
# wall_da_delay.yaml (Tc/2 D/A delay), wall_slow_actuator.yaml (the thesis' 500 Hz loop).
name: one_dof_wall
description: Textbook sampled virtual wall (ZOH only, fast current loop) on the 1-DOF rig.
duration: 3.0
device: {type: one_dof}
rates:
  Tc: 0.001
  dt: 0.0001          # Tc/10; RK4 (the rig's MJCF) is exact to ~1e-8 here
actuators:
  amplifier_time_constant_s: 2.0e-6
  kollmorgen_1214: {current_bandwidth_hz: 20000.0}
operator: null
environment: {type: wall, K: 3000.0, B: 0.0, normal: z}
controller: {type: virtual_wall}
logging: {rrd: false}
