<mujoco model="one_dof scene">
  <!-- Open with: python -m mujoco.viewer --mjcf models/one_dof/scene.xml -->
  <include file="one_dof.xml"/>

  <statistic center="0 0 0" extent="0.4"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-15"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="64" height="384"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.0" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" pos="0 0 -0.17" material="groundplane" contype="0" conaffinity="0"/>
    <camera name="front" pos="0.45 -0.45 0.15" xyaxes="0.707 0.707 0 -0.15 0.15 0.98"/>
  </worldbody>
</mujoco>
