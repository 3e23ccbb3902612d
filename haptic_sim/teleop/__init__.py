"""Master-slave teleoperation: the haptic interface (master, the operator's hand on
its knob) drives the S.L.O.T.H. (slave) over a delayed, lossy channel.

- :mod:`.channel`: the communication channel, one direction per :class:`~.channel.DelayLine`;
- :mod:`.stabiliser`: the time-domain passivity observer/controller (Ryu, Artigas & Preusche
  2010), pure and unit-tested;
- :mod:`.coupling`: the two architectures (position-force, position-position) and the
  master-to-slave mapping;
- :mod:`.slave`: the slave plant (S.L.O.T.H. + probe + wrist force sensor + rigid block);
- :mod:`.loop`: the two plants in lockstep, one controller period at a time;
- :mod:`.stability`: the instability detector (status ``unstable``);
- :mod:`.theory`: the literature's delay predictions for the couplings;
- :mod:`.metrics`, :mod:`.outputs`, :mod:`.scene`, :mod:`.recording`, :mod:`.figure`:
  metrics.json, the run's files (through outputs.run_files), the composed two-robot scene,
  its rerun recording and its report.png.

docs/teleop.md describes the whole and gives the measured figures.
"""
