<mujoco model="pair_contact scene">
  <include file="pair_contact.xml"/>
  <statistic center="0 0 0.3" extent="1.6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <worldbody>
    <light pos="0 -2 3" dir="0 0.5 -1" directional="true"/>
    <camera name="front" pos="0 -3.2 0.2" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
