# A 2 x 2 grid: the impedance controller's proportional gain against the virtual
# spring's stiffness, on a short (0.5 s) run of the default spring scenario.
#
#   haptic-sim sweep scenarios/sweeps/example.yaml --out out/sweeps/example
#   haptic-sim sweep-summary out/sweeps/example
#
# base: a scenario file (relative to this file, else to the repository root) or an
# inline scenario mapping.  set: fixed overrides.  axes: grid (lists or ranges), zip
# (lists varied together) and sample (random or Latin-hypercube points); every path is
# a dotted path into the scenario, the same as `haptic-sim run --set`.
name: example
description: Kp x K on the default spring scenario (trajectory 1), 0.5 s per run.
base: ../default.yaml
set:
  duration: 0.5
axes:
  grid:
    controller.Kp: [1.0, 3.0]
    environment.K: {range: {start: 150.0, stop: 300.0, num: 2}}
