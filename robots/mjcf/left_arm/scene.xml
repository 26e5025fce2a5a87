<mujoco model="left_arm scene">
  <include file="left_arm.xml"/>
  <statistic center="0 0 0.3" extent="1.6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
              reflectance="0.2"/>
  </asset>
  <worldbody>
    <light pos="0 -2 3" dir="0 0.5 -1" directional="true"/>
    <!-- visual only: the arms may reach below the floor plane without contact -->
    <geom name="floor" pos="0 0 -1.2" size="0 0 0.05" type="plane" material="groundplane"
          contype="0" conaffinity="0"/>
    <!-- looks along +y: x to the right, z up, as in the paper's figures -->
    <camera name="front" pos="0 -3.2 0.2" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
