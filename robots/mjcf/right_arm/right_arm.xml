<!-- The right arm of Larochelle & McCarthy (1991) holding the workpiece (link H) at its right end.
     Numbers from the paper's table; see README.md in robots/mjcf. -->
<mujoco model="right_arm">
  <compiler angle="radian" autolimits="true"/>
  <!-- gravity along -z; the arms move in the vertical x-z plane -->
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <!-- axis 0 -1 0: positive angles turn +x towards +z (counter-clockwise seen with x right, z up) -->
    <joint type="hinge" axis="0 -1 0" damping="0" armature="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" group="1"/>
    <default class="shoulder"><joint actuatorfrcrange="-452 452"/></default>
    <default class="elbow"><joint actuatorfrcrange="-226 226"/></default>
    <default class="wrist"><joint actuatorfrcrange="-67.8 67.8"/></default>
    <default class="link"><geom type="capsule"/></default>
    <default class="bar"><geom type="box" rgba="0.85 0.55 0.2 1"/></default>
  </default>
  <worldbody>
    <!-- one joint-less root so that Pinocchio's MJCF parser (first body tree only) sees every body -->
    <body name="root">
      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
      <body name="right_K" pos="0.25 0 0">
        <joint name="right_theta" class="shoulder"/>
        <!-- link K: 0.6136 m, 29.5 kg, uniform rod: I = m l^2/12 -->
        <inertial pos="0.3068 0 0" mass="29.5" diaginertia="0.00295 0.9255746933 0.9255746933"/>
        <geom class="link" fromto="0 0 0 0.6136 0 0" size="0.03" rgba="0.35 0.45 0.7 1"/>
        <body name="right_L" pos="0.6136 0 0">
          <joint name="right_phi" class="elbow"/>
          <!-- link L: 0.5128 m, 6.81 kg -->
          <inertial pos="0.2564 0 0" mass="6.81" diaginertia="0.000681 0.1492319792 0.1492319792"/>
          <geom class="link" fromto="0 0 0 0.5128 0 0" size="0.025" rgba="0.45 0.6 0.8 1"/>
          <site name="right_wrist" pos="0.5128 0 0"/>
          <body name="bar" pos="0.5128 0 0">
            <joint name="right_psi" class="wrist"/>
            <!-- link H, the workpiece: 0.7620 m uniform bar held rigidly at one end by the
                 right hand; its mass is the payload (default 10 lb = 4.5359237 kg, changed at run time) -->
            <inertial pos="0.381 0 0" mass="4.5359237" diaginertia="0.00045359237 0.2194797401 0.2194797401"/>
            <geom class="bar" pos="0.381 0 0" size="0.381 0.018 0.018"/>
            <site name="bar_right_end" pos="0 0 0"/>
            <site name="bar_center" pos="0.381 0 0"/>
            <site name="bar_left_end" pos="0.762 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="right_theta" joint="right_theta" ctrlrange="-452 452"/>
    <motor name="right_phi" joint="right_phi" ctrlrange="-226 226"/>
    <motor name="right_psi" joint="right_psi" ctrlrange="-67.8 67.8"/>
  </actuator>
</mujoco>
