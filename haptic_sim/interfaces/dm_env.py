"""A scenario as a ``dm_env.Environment``: one step is one controller period Tc.

Every scenario file is an environment, for any device (the loop it steps,
:class:`haptic_sim.cosim.CoSimulation`, is the same for all). The agent is in the
controller's place:

- **action** (``action="current"``, default): the motor current references i_ref [A], one
  per motor in actuator order, bounded by each motor's peak current; held (ZOH, with the
  scenario's D/A and computation delays) over the period. ``action="force"``: the desired
  force F_d on the operator's hand [N] (frame O), rendered by the scenario's controller
  (the impedance controller of eq. 8.2-8.3 on the haptic interface) in place of its
  virtual environment; its signals are logged as in ``haptic-sim run``.
- **observation** (each array named and unit-suffixed as its signal in haptic_sim.signals,
  e.g. ``theta_mot_rad``): exactly the readings the controllers get (controllers.base.Reading):
  ``t`` [s], ``theta_mot`` (resolver angles [rad]) and, on a device with a force sensor,
  ``force`` (the force the knob applies on the hand [N]); plus ``true_state``, MuJoCo's
  state for analysis only (never for a controller): ``qpos``, ``qvel``, the knob's ``P``
  [m] and ``V`` [m/s], the operator's force on the knob ``F_op`` [N], the motor currents
  ``i`` [A] and torques ``tau_m`` [N m].
- **reward**: the force-tracking error of the scenario's task, r = -||F_d(P, V) - F_h||
  [N], with F_d the scenario's virtual environment at the true knob position and velocity
  and F_h = -F_op the true force on the operator's hand (so it needs no force sensor and
  is noise-free); ``reward="none"`` gives 0.
- **termination**: divergence of the run (the loop's checks: non-finite state, constraint
  gap, MuJoCo warnings, a failing controller) ends the episode with discount 0; the
  scenario's duration truncates it with discount 1.

After an episode :meth:`HapticSimEnv.result` is the run as :func:`haptic_sim.cosim.simulate`
returns it (log, status), and :meth:`HapticSimEnv.write_files` writes the files of a
``haptic-sim run`` of it (metrics.json, timeseries.parquet, run.rrd, report.png,
scenario.resolved.json: outputs.run_files).

dm_control's tools work on it: :attr:`HapticSimEnv.physics` is a ``dm_control.mujoco.Physics``
on the loop's own MjModel/MjData (named indexing, rendering), and ``haptic-sim view`` opens
the run in ``dm_control.viewer`` (:func:`launch_viewer`).
"""
from __future__ import annotations

import time

import dm_env
import numpy as np
from dm_env import specs

from haptic_sim import signals as S
from haptic_sim.controllers.base import Reading
from haptic_sim.config.controller import FORCE_CONTROLLERS
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.cosim import CoSimulation, RunResult, build_controller, warm_up

ACTIONS = ("current", "force")
REWARDS = ("force_error", "none")


class CommandedForce:
    """The virtual environment of a controller driven by an agent: F_d is the last action."""

    def __init__(self):
        self.F_d = np.zeros(3)

    def desired_force(self, x, v) -> np.ndarray:
        return self.F_d


class HapticSimEnv(dm_env.Environment):
    """The scenario ``scn`` as a dm_env environment (module docstring)."""

    def __init__(self, scn: Scenario, action: str = "current", reward: str = "force_error"):
        if action not in ACTIONS:
            raise ScenarioError(f"action {action!r}: use one of {list(ACTIONS)}")
        if reward not in REWARDS:
            raise ScenarioError(f"reward {reward!r}: use one of {list(REWARDS)}")
        if action == "force" and scn.controller.type not in FORCE_CONTROLLERS:
            raise ScenarioError(f"action 'force' renders F_d with the scenario's controller, but controller.type "
                                f"{scn.controller.type!r} renders no force: use one of {list(FORCE_CONTROLLERS)}")
        self.scn, self._action, self._reward = scn, action, reward
        self._commanded = CommandedForce() if action == "force" else None
        self.sim: CoSimulation | None = None
        self._physics = None
        self._reset_next = True
        self._wall = [0.0, 0.0]  #: time.perf_counter() at the episode's reset and at its last step [s]
        self._build()

    # ---- episode ---------------------------------------------------------------------
    def _build(self) -> None:
        if self.scn.device.backend != "mujoco":
            raise ScenarioError("device.backend: the dm_env view's true state is MuJoCo's qpos and qvel; set "
                                "device.backend: mujoco")
        commanded = self._commanded
        make = None if commanded is None else (lambda scn, environment, pl: build_controller(scn, commanded, pl))
        self.sim = CoSimulation(self.scn, make)
        self._physics = None
        if make is not None:
            warm_up(lambda: make(self.scn, commanded, self.sim.pl), self.sim.reading, self.sim.controller)

    def reset(self) -> dm_env.TimeStep:
        if self.sim is None or self.sim.k > 0 or not self.sim.ok:
            self._build()
        self._reset_next = False
        self._wall[:] = [time.perf_counter()] * 2
        if self._commanded is not None:
            self._commanded.F_d[:] = 0.0
        self.sim.check()  # a broken initial state ends the episode at the first step
        return dm_env.restart(self._observation(self.sim.sample()))

    def step(self, action) -> dm_env.TimeStep:
        """The action at sample k, held to k + 1; the same order as simulate(): command,
        log row k, physics to (k + 1) Tc, divergence check, sensors. The episode's last
        action is the one at the last sample (logged, not stepped), as in simulate()."""
        if self._reset_next:
            return self.reset()
        sim = self.sim
        if sim.ok:
            if self._commanded is None:
                sim.command(np.asarray(action, dtype=float).reshape(len(sim.motors)))
            else:
                self._commanded.F_d[:] = np.asarray(action, dtype=float).reshape(3)
                sim.control()
        sim.record()
        if sim.ok and sim.k < sim.n_samples:
            sim.advance()
            if sim.check():
                sim.sample()
            else:
                sim.record()  # the state the run diverged in, as simulate() logs it
            kind = dm_env.transition if sim.ok else dm_env.termination
        else:  # the controller failed, or the last sample's action is logged: the end
            kind = dm_env.truncation if sim.ok else dm_env.termination
        self._reset_next = kind is not dm_env.transition
        self._wall[1] = time.perf_counter()
        return kind(self._reward_now(), self._observation(sim.reading))

    def result(self, wall_time_s: float = float("nan")) -> RunResult:
        """The episode so far as a run (log with the post-run columns filled)."""
        return self.sim.result(wall_time_s)

    def write_files(self, out_dir, rrd: bool = True, report: bool = True) -> dict:
        """Write the episode so far as ``haptic-sim run`` writes a run into ``out_dir`` (made if
        missing; ``rrd``: run.rrd, ``report``: report.png); returns its metrics. Their wall
        time is the episode's, from its reset to its last step, the agent's time included."""
        from pathlib import Path

        from haptic_sim.outputs.run_files import write_run_files
        from haptic_sim.run import cosim_files

        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        files = cosim_files(self.scn, self.result(self._wall[1] - self._wall[0]))
        return write_run_files(out_dir, files, rrd=rrd and self.scn.logging.rrd, report=report)

    # ---- observation, reward ------------------------------------------------------------
    def _observation(self, reading: Reading) -> dict:
        sim, d = self.sim, self.sim.data
        obs = {"t": np.array(reading.t, dtype=float), "theta_mot": np.array(reading.theta_mot, dtype=float)}
        if sim.force_sensor is not None:
            obs["force"] = np.array(reading.force, dtype=float)
        obs["true_state"] = {
            "qpos": d.qpos.copy(), "qvel": d.qvel.copy(), "P": sim.P_now().copy(), "V": sim.V_now().copy(),
            "F_op": sim.F_op.copy(), "i": np.array(sim.actuators.current, dtype=float),
            "tau_m": d.actuator_force.copy(),
        }
        return obs

    def _reward_now(self) -> float:
        if self._reward == "none":
            return 0.0
        sim = self.sim
        # F_d at the true P, V of this sample: the loop's own evaluation (CoSimulation.check),
        # by an environment of its own, so a stateful law (the obstacle's time ramp) is not
        # stepped a second time per sample, neither the controller's
        err = float(np.linalg.norm(sim.F_d_true + sim.F_op))  # F_d - F_h, F_h = -F_op
        return -err if np.isfinite(err) else -np.inf

    # ---- specs -----------------------------------------------------------------------------
    def action_spec(self):
        if self._commanded is not None:
            return _spec(S.F_D)
        i_peak = np.array([m.i_peak for m in self.sim.motors])
        return specs.BoundedArray((len(i_peak),), float, -i_peak, i_peak, name=S.I_REF.array_name)

    def observation_spec(self):
        m, n = self.sim.model, len(self.sim.motors)
        out = {"t": _spec(S.T), "theta_mot": _spec(S.THETA_MOT, n)}
        if self.sim.force_sensor is not None:
            out["force"] = _spec(S.F_M)
        out["true_state"] = {
            "qpos": specs.Array((m.nq,), float, name="qpos"), "qvel": specs.Array((m.nv,), float, name="qvel"),
            "P": _spec(S.P), "V": _spec(S.V_KNOB), "F_op": _spec(S.F_OP), "i": _spec(S.I_MOT, n),
            "tau_m": _spec(S.TAU_M, m.nu),  # every actuator's force: the motors', then any passive ones
        }
        return out

    def reward_spec(self):
        return specs.Array((), float, name="reward")

    def discount_spec(self):
        return specs.BoundedArray((), float, 0.0, 1.0, name="discount")

    # ---- dm_control -------------------------------------------------------------------------
    @property
    def physics(self):
        """A ``dm_control.mujoco.Physics`` on the loop's MjData (the same memory: named
        indexing such as ``physics.named.data.qpos``, rendering, dm_control.viewer)."""
        if self._physics is None:
            from dm_control.mujoco import Physics, wrapper

            self._physics = Physics(wrapper.MjData(self.sim.data))
        return self._physics

    def control_timestep(self) -> float:
        """The controller period Tc [s] (one step)."""
        return self.scn.rates.Tc


def _spec(signal: S.Signal, n: int | None = None) -> specs.Array:
    """The spec of a signal as one array: a scalar, three axes or ``n`` indices."""
    shape = () if signal.shape == "scalar" else (len(signal.indices(n)),)
    return specs.Array(shape, float, name=signal.array_name)


def reading_of(observation: dict) -> Reading:
    """The controller's Reading from an observation (NaN force without a force sensor)."""
    force = observation.get("force", np.full(3, np.nan))
    return Reading(float(observation["t"]), observation["theta_mot"], force)


class ControllerPolicy:
    """The scenario's own controller as a policy of :class:`HapticSimEnv` (``action="current"``):
    built and reset on each FIRST step, it sees only the readings (``reading_of``); its
    signals are logged with the episode (so its result is a ``haptic-sim run``'s)."""

    def __init__(self, env: HapticSimEnv):
        self.env = env
        self.controller = None

    def __call__(self, time_step: dm_env.TimeStep) -> np.ndarray:
        reading = reading_of(time_step.observation)
        if time_step.first() or self.controller is None:
            sim, scn = self.env.sim, self.env.scn
            self.controller = build_controller(scn, sim.environment, sim.pl)
            self.controller.reset(reading)
            # the spare's step on an environment of its own (a stateful law is not advanced)
            warm_up(lambda: build_controller(scn, scn.environment.build(sim.P0, sim.Tc), sim.pl), reading)
            sim.log_signals_of(self.controller)
        return self.controller.step(reading)


def launch_viewer(scn: Scenario) -> None:
    """``dm_control.viewer`` on the scenario, driven by its own controller (mouse
    perturbations: double-click a body, Ctrl + drag; the operator's hand keeps acting on
    the knob)."""
    from dm_control import viewer

    env = HapticSimEnv(scn)
    viewer.launch(env, policy=ControllerPolicy(env))
