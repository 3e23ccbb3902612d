# The delay sweep: one-way delay (both directions) x architecture x stabiliser on
# the contact scenario (approach, press, hold, release, retract), 44 runs at dt = 0.25 ms.
#
#   haptic-sim sweep scenarios/teleop/delay_sweep.yaml --out out/teleop/delay_sweep
#   haptic-sim sweep-summary out/teleop/delay_sweep
#
# The status column is the instability checks' verdict (haptic_sim/engine/stability.py);
# docs/teleop.md reads the table: the delay at which each unstabilised architecture goes
# unstable against the literature's prediction for these gains, and the stabilised loop.
name: teleop_delay_sweep
description: One-way delay 0-200 ms x {position-force, position-position} x {no stabiliser, TDPA} on the contact scenario.
base: contact.yaml
set:
  logging.rrd: false
  # the stability boundary needs the smaller physics step: at the default 0.5 ms the
  # position-force loop still passes 3 ms one way, at 0.25 and 0.125 ms it goes unstable
  # there and passes 2 ms at both (docs/teleop.md, "Convergence")
  rates.dt: 0.00025
axes:
  grid:
    teleop.channel.delay_s: [0.0, 0.001, 0.002, 0.003, 0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2]
    teleop.architecture: [position_force, position_position]
    teleop.stabiliser.type: [none, tdpa]
