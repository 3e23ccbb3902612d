# The slave's probe on the rigid block: approach (the probe tip comes down 28 mm, to
# 2 mm above the block's top), press (the hand goes 12 mm further, slowly: the tip touches at
# about 15 mm/s and with the coupling's 1500 N/m the last 10 mm ask about 15 N of the slave),
# hold, release, retract. Position-force at zero delay: the operator feels the wrist sensor's
# contact force, rendered by the master's impedance controller.
#
#   haptic-sim run scenarios/teleop/contact.yaml --out out/teleop/contact
name: teleop_contact
description: Approach, press, hold, release and retract on the block; position-force, zero delay.
duration: 4.6
operator:
  trajectory:
    type: waypoints
    # master displacements (1:1 to the slave): approach, press, hold, release, retract
    points: [[0.0, 0.0, -0.028], [0.0, 0.0, -0.040], [0.0, 0.0, -0.040], [0.0, 0.0, -0.028], [0.0, 0.0, 0.0]]
    durations: [0.8, 1.2, 1.0, 0.6, 0.8]
environment: {type: none}
teleop:
  architecture: position_force
