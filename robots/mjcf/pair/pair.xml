<!-- The cooperating pair of Larochelle & McCarthy (1991): two arms holding one workpiece (link H).
     The bar is the third link of the left arm (held rigidly by the left hand at its left end); the
     right hand grips its right end: a `connect` equality closes the loop at the right wrist point and
     the right wrist motor psi acts between the right forearm and the bar through a fixed tendon
     whose length is  theta_l + phi_l + psi_l - theta_r - phi_r = psi_r - pi.  This keeps every
     moving body massive (the hands are massless in the paper). See README.md in robots/mjcf. -->
<mujoco model="pair">
  <compiler angle="radian" autolimits="true"/>
  <!-- gravity along -z; the arms move in the vertical x-z plane -->
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <!-- axis 0 -1 0: positive angles turn +x towards +z (counter-clockwise seen with x right, z up) -->
    <joint type="hinge" axis="0 -1 0" damping="0" armature="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" group="1"/>
    <!-- No actuatorfrcrange on the pair's joints: MuJoCo clamps the SUM of the motors acting on a
         joint to it, and the right wrist's tendon motor acts on all five joints (left psi would
         be cut from 67.8 + 67.8 to 67.8 N m). The motor limits are the actuators' ctrlrange. -->
    <default class="shoulder"/>
    <default class="elbow"/>
    <default class="wrist"/>
    <default class="link"><geom type="capsule"/></default>
    <default class="bar"><geom type="box" rgba="0.85 0.55 0.2 1"/></default>
  </default>
  <worldbody>
    <!-- one joint-less root so that Pinocchio's MJCF parser (first body tree only) sees every body -->
    <body name="root">
      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
      <body name="left_K" pos="-0.25 0 0">
        <joint name="left_theta" class="shoulder"/>
        <!-- link K: 0.6136 m, 29.5 kg, uniform rod: I = m l^2/12 -->
        <inertial pos="0.3068 0 0" mass="29.5" diaginertia="0.00295 0.9255746933 0.9255746933"/>
        <geom class="link" fromto="0 0 0 0.6136 0 0" size="0.03" rgba="0.35 0.45 0.7 1"/>
        <body name="left_L" pos="0.6136 0 0">
          <joint name="left_phi" class="elbow"/>
          <!-- link L: 0.5128 m, 6.81 kg -->
          <inertial pos="0.2564 0 0" mass="6.81" diaginertia="0.000681 0.1492319792 0.1492319792"/>
          <geom class="link" fromto="0 0 0 0.5128 0 0" size="0.025" rgba="0.45 0.6 0.8 1"/>
          <site name="left_wrist" pos="0.5128 0 0"/>
          <body name="bar" pos="0.5128 0 0">
            <joint name="left_psi" class="wrist"/>
            <!-- link H, the workpiece: 0.7620 m uniform bar held rigidly at one end by the
                 left hand; its mass is the payload (default 10 lb = 4.5359237 kg, changed at run time) -->
            <inertial pos="0.381 0 0" mass="4.5359237" diaginertia="0.00045359237 0.2194797401 0.2194797401"/>
            <geom class="bar" pos="0.381 0 0" size="0.381 0.018 0.018"/>
            <site name="bar_left_end" pos="0 0 0"/>
            <site name="bar_center" pos="0.381 0 0"/>
            <site name="bar_right_end" pos="0.762 0 0"/>
          </body>
        </body>
      </body>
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
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- stiff: solref 0.002 s (2 x timestep), solimp 0.9999 keeps the loop closed to ~1e-6 m -->
    <connect name="right_grip" site1="bar_right_end" site2="right_wrist" solref="0.002 1"
             solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <tendon>
    <!-- the right wrist angle psi_r = alpha + pi - theta_r - phi_r, alpha = theta_l + phi_l + psi_l -->
    <fixed name="right_psi">
      <joint joint="left_theta" coef="1"/>
      <joint joint="left_phi" coef="1"/>
      <joint joint="left_psi" coef="1"/>
      <joint joint="right_theta" coef="-1"/>
      <joint joint="right_phi" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="left_theta" joint="left_theta" ctrlrange="-452 452"/>
    <motor name="left_phi" joint="left_phi" ctrlrange="-226 226"/>
    <motor name="left_psi" joint="left_psi" ctrlrange="-67.8 67.8"/>
    <motor name="right_theta" joint="right_theta" ctrlrange="-452 452"/>
    <motor name="right_phi" joint="right_phi" ctrlrange="-226 226"/>
    <motor name="right_psi" tendon="right_psi" ctrlrange="-67.8 67.8"/>
  </actuator>
</mujoco>
