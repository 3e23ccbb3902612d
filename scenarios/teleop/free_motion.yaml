# Teleoperation in free space: the operator moves the haptic interface's knob along a
# 3-4-5 path of four 40 mm moves (x, y, z, back); the S.L.O.T.H. follows 1:1 through the
# position-force architecture at zero delay. The probe stays 30 mm above the block.
#
#   haptic-sim run scenarios/teleop/free_motion.yaml --out out/teleop/free_motion
name: teleop_free_motion
description: Master-slave teleoperation in free space, position-force, zero delay.
duration: 3.0
operator:
  trajectory:
    type: waypoints
    points: [[0.04, 0.0, 0.0], [0.04, 0.04, 0.0], [0.04, 0.04, 0.02], [0.0, 0.0, 0.0]]
    durations: [0.6, 0.6, 0.6, 0.8]
environment: {type: none}
teleop:
  architecture: position_force
