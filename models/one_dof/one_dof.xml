<!-- The 1-DOF reference rig of haptic-sim (models/one_dof/README.md): a carriage on a
     vertical rail, driven by a Kollmorgen 1214 through a capstan of radius r = 10 mm.
     Every number is in haptic_sim/devices/one_dof/params.py, with its reason in the
     README; `haptic-sim check-model models/one_dof/scene.xml` checks that they agree. -->
<mujoco model="one_dof">
  <compiler angle="radian" autolimits="true"/>
  <custom>
    <text name="haptic_sim.device" data="one_dof"/>
  </custom>
  <!-- RK4: the plant is linear between control updates, so RK4 at dt = Tc/10 is exact to
       ~(omega dt)^4 / 120; semi-implicit Euler moves the position a step early (x_{n+1} uses
       v_{n+1}), a lead of dt/2 that raises the sampled wall's K_max by Tc / (Tc - dt) -->
  <option timestep="0.0001" integrator="RK4" gravity="0 0 -9.81"/>
  <default>
    <default class="one_dof">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <default class="frame">
        <geom rgba="0.45 0.45 0.5 1"/>
      </default>
      <default class="moving">
        <geom rgba="0.2 0.35 0.8 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="frame" childclass="frame">
      <geom name="rail" type="box" size="0.006 0.012 0.16" pos="0.022 0 0"/>
      <geom name="motor_housing" type="cylinder" size="0.03 0.025" pos="0.022 -0.05 0.17" euler="1.5707963 0 0"/>
      <geom name="capstan_drum" type="cylinder" size="0.010 0.012" pos="0.022 -0.015 0.17" euler="1.5707963 0 0"
        rgba="0.7 0.7 0.72 1"/>
      <geom name="base" type="box" size="0.05 0.05 0.005" pos="0.022 0 -0.165"/>
    </body>
    <!-- x = 0 at the 'rest' keyframe; P = (0, 0, x) in frame O -->
    <body name="carriage" childclass="moving">
      <!-- damping = b [N s/m]; armature = J_rotor / r^2 = 1.98e-5 / 0.010^2 [kg] -->
      <joint name="x" type="slide" axis="0 0 1" damping="2.0" armature="0.198"/>
      <inertial pos="0 0 0" mass="0.4" diaginertia="2e-4 2e-4 2e-4"/>
      <geom name="carriage" type="box" size="0.01 0.02 0.025" pos="0.008 0 0"/>
      <body name="handle">
        <geom name="handle" type="capsule" fromto="0 0 0 -0.07 0 0" size="0.009" rgba="0.8 0.15 0.15 1"/>
        <site name="handle" pos="0 0 0" size="0.004"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- ctrl is the rotor torque [N m] (ctrlrange = +-C_max of Fig. 2.10); gear = 1/r [1/m] -->
    <motor name="motor" joint="x" gear="100" ctrlrange="-1.99 1.99"/>
  </actuator>
  <keyframe>
    <key name="rest" qpos="0" qvel="0"/>
  </keyframe>
</mujoco>
