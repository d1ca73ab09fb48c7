<!--
  Scene for the TSLIP robot: the ground, light, a camera that follows the trunk, and what pins the stance foot:
  a connect constraint from the foot site to a mocap anchor that the simulation places at each touch-down point
  and switches on at touch-down, off at take-off. The ground has no contact: the constraint is the contact.

  The ground is drawn by two long boxes on mocap bodies: the level before the next edge of the terrain and the
  level after it (tslip_mj.core.terrain). Each simulation places them for its own terrain; on flat ground both lie
  at y = 0. Their sizes say only how far they reach.
-->
<mujoco model="tslip_scene">
  <include file="tslip.xml"/>

  <!-- The ground boxes are long: the view's extent (near and far clipping) is set by the runner's size instead. -->
  <statistic extent="3" center="0 0 1"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 -3 4" dir="0 0.6 -0.8" directional="true"/>
    <camera name="side" mode="trackcom" pos="0 -4 1" xyaxes="1 0 0 0 0 1"/>
    <body name="ground_near" mocap="true">
      <geom name="ground_near" type="box" size="500 2 0.25" material="grid" contype="0" conaffinity="0"/>
    </body>
    <body name="ground_far" mocap="true">
      <geom name="ground_far" type="box" size="500 2 0.25" material="grid" contype="0" conaffinity="0"/>
    </body>
    <body name="anchor" mocap="true">
      <site name="anchor" type="sphere" size="0.02" rgba="0.9 0.3 0.2 1"/>
    </body>
  </worldbody>

  <equality>
    <connect name="stance_foot" site1="foot" site2="anchor" active="false"/>
  </equality>
</mujoco>
