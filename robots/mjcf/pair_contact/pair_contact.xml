<!-- The cooperating pair with the bar held by contact and friction (issue 15): the bar is a free
     body of the x-z plane (slide x, slide z, hinge about -y), each wrist carries a hand with a
     flat pad whose face lies on the bar's end face. No equality closes the loop: the pads'
     normal force (the squeeze the plan chose) and Coulomb friction hold the bar. Links, motors
     and limits are those of ../pair/pair.xml; the code sets the payload and the friction
     coefficient at run time (torus_bench.sim.contact). See README.md in this folder. -->
<mujoco model="pair_contact">
  <compiler angle="radian" autolimits="true"/>
  <!-- elliptic cone: |f_t| <= mu f_n exactly (the pyramid is exact too in the plane, but
       elliptic leaves no doubt); timestep 0.1 ms because the contacts' time constant
       (solref 0.2 ms) must be at least two steps; why so stiff, and the hands' inertia:
       README.md -->
  <option timestep="0.0001" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"
          impratio="100" iterations="200" tolerance="1e-12"/>
  <default>
    <joint type="hinge" axis="0 -1 0" damping="0" armature="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" group="1"/>
    <default class="link"><geom type="capsule"/></default>
    <!-- pads: only pad-bar contacts exist (pad contype 1 / conaffinity 0, bar 0 / 1) -->
    <default class="pad">
      <geom type="box" contype="1" conaffinity="0" condim="3" friction="0.5 0 0"
            solref="0.0002 1" solimp="0.99 0.999 0.0001 0.5 2"
            rgba="0.2 0.7 0.3 1"/>
    </default>
  </default>
  <worldbody>
    <body name="root">
      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
      <body name="left_K" pos="-0.25 0 0">
        <joint name="left_theta"/>
        <inertial pos="0.3068 0 0" mass="29.5" diaginertia="0.00295 0.9255746933 0.9255746933"/>
        <geom class="link" fromto="0 0 0 0.6136 0 0" size="0.03" rgba="0.35 0.45 0.7 1"/>
        <body name="left_L" pos="0.6136 0 0">
          <joint name="left_phi"/>
          <inertial pos="0.2564 0 0" mass="6.81" diaginertia="0.000681 0.1492319792 0.1492319792"/>
          <geom class="link" fromto="0 0 0 0.5128 0 0" size="0.025" rgba="0.45 0.6 0.8 1"/>
          <site name="left_wrist" pos="0.5128 0 0"/>
          <!-- the hand: x along the bar (towards its right end); the pad face at x = 0 is the
               grip point, the pad lies behind it (x < 0) -->
          <body name="left_hand" pos="0.5128 0 0">
            <joint name="left_psi"/>
            <inertial pos="-0.005 0 0" mass="0.1" diaginertia="5e-3 5e-3 5e-3"/>
            <geom name="left_pad" class="pad" pos="-0.005 0 0" size="0.005 0.03 0.03"/>
            <site name="left_grip" pos="0 0 0"/>
          </body>
        </body>
      </body>
      <body name="right_K" pos="0.25 0 0">
        <joint name="right_theta"/>
        <inertial pos="0.3068 0 0" mass="29.5" diaginertia="0.00295 0.9255746933 0.9255746933"/>
        <geom class="link" fromto="0 0 0 0.6136 0 0" size="0.03" rgba="0.35 0.45 0.7 1"/>
        <body name="right_L" pos="0.6136 0 0">
          <joint name="right_phi"/>
          <inertial pos="0.2564 0 0" mass="6.81" diaginertia="0.000681 0.1492319792 0.1492319792"/>
          <geom class="link" fromto="0 0 0 0.5128 0 0" size="0.025" rgba="0.45 0.6 0.8 1"/>
          <site name="right_wrist" pos="0.5128 0 0"/>
          <!-- hand angle theta_r + phi_r + psi_r = alpha + pi: x points along the bar towards
               its left end -->
          <body name="right_hand" pos="0.5128 0 0">
            <joint name="right_psi"/>
            <inertial pos="-0.005 0 0" mass="0.1" diaginertia="5e-3 5e-3 5e-3"/>
            <geom name="right_pad" class="pad" pos="-0.005 0 0" size="0.005 0.03 0.03"/>
            <site name="right_grip" pos="0 0 0"/>
          </body>
        </body>
      </body>
    </body>
      <!-- the workpiece: 0.762 m, box cross-section 0.036 m x 0.036 m (as in ../pair/pair.xml),
           free in the plane; mass and inertia set to the payload at run time. MuJoCo only:
           Pinocchio is not used with this model (the plan comes from ../pair). -->
      <body name="bar" pos="0 0 0">
        <joint name="bar_x" type="slide" axis="1 0 0"/>
        <joint name="bar_z" type="slide" axis="0 0 1"/>
        <joint name="bar_alpha" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 0" mass="4.5359237" diaginertia="0.00045359237 0.2194797401 0.2194797401"/>
        <geom name="bar" type="box" size="0.381 0.018 0.018" contype="0" conaffinity="1"
              condim="3" friction="0.5 0 0" solref="0.0002 1" solimp="0.99 0.999 0.0001 0.5 2"
              rgba="0.85 0.55 0.2 1"/>
        <site name="bar_center" pos="0 0 0"/>
        <site name="bar_left_end" pos="-0.381 0 0"/>
        <site name="bar_right_end" pos="0.381 0 0"/>
    </body>
  </worldbody>
  <!-- Each motor: force = ctrl - kp q - kd qdot, clamped to the motor limit (forcerange). The
       code sets ctrl = tau_plan + kp q_ref + kd qdot_ref and kp, kd (biasprm) per run, so the
       PD's damping is integrated implicitly (implicitfast): the 0.1 kg hands are light, an
       explicit PD on them would be unstable at any useful gain. -->
  <actuator>
    <general name="left_theta" joint="left_theta" forcerange="-452 452" biastype="affine"/>
    <general name="left_phi" joint="left_phi" forcerange="-226 226" biastype="affine"/>
    <general name="left_psi" joint="left_psi" forcerange="-67.8 67.8" biastype="affine"/>
    <general name="right_theta" joint="right_theta" forcerange="-452 452" biastype="affine"/>
    <general name="right_phi" joint="right_phi" forcerange="-226 226" biastype="affine"/>
    <general name="right_psi" joint="right_psi" forcerange="-67.8 67.8" biastype="affine"/>
  </actuator>
</mujoco>
