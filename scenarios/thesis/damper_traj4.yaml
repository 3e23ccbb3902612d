# Thesis §8.3.2, Fig. 8.34-8.35: dissipative environment, trajectory 4.
name: damper_traj4
description: >
  Virtual damper Z_d = B = 40 N s/m (§8.3.2: "about 40 N at most"); hand on the spiral of
  trajectory 4 (2 turns/s, radius 0.05 m and pitch 0.03 m per turn). The run lasts the
  0.2 s acceleration segment (0.1 s of trajectory time) plus two turns (§4.7), 1.1 s: the
  spiral is not stopped inside the run, since a hand cannot halt 1.3 m/s in one step.
duration: 1.1
operator:
  trajectory: {type: traj4, ramp_duration: 0.2, turns: null}
environment: {type: damper, B: 40.0}
