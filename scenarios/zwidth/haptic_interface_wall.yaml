# Z-width of the haptic interface: a virtual floor through the start
# point P0 = [0, 0, 0.511] m (normal +z), rendered by the baseline impedance controller
# (force feedback, eq. 8.3), with the operator's hand pressing the knob into it.
#
#   haptic-sim zwidth scenarios/zwidth/haptic_interface_wall.yaml --out out/zwidth/hi
#   haptic-sim zwidth-report        # this map at Tc = 0.5, 1, 2 ms, with and without the
#                                   # D/A delay, into docs/zwidth.md
#
# The hand (K_T = 2000 N/m, R_T = 20 N s/m, the grasp of every scenario, operator docs in
# haptic_sim/config/scenario.py) is held 2 mm inside the wall from t = 0 (a step: approach 0 s),
# so it presses with up to 4 N; each run is the response of the contact to that step load.
#
# dt = Tc/16 = 62.5 us, not the model's 0.5 ms: the semi-implicit Euler integrator moves the
# plant about dt/2 early, an O(dt) lead that makes the wall look more stable (docs/zwidth.md
# has K_max against dt). The current loops add no lead: the torque is their exact mean over
# each step (with the end-of-step torque K_max at B = 0 was 28.9, 18.1, 15.1, 14.0 kN/m at
# dt = Tc/2, /4, /8, /16).
name: haptic_interface_wall
description: Virtual floor through P0 (normal +z) pressed by the hand; baseline impedance controller.
duration: 1.5
rates: {Tc: 0.001, dt: 6.25e-5}
operator:
  trajectory: {type: hold, start_offset: [0.0, 0.0, -0.002], approach_duration: 0.0}
environment: {type: wall, K: 2000.0, B: 0.0, normal: z}
logging: {rrd: false}
