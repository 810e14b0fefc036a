<!--
  Grav-like parallel gripper (Flexiv Grav GN01 figures: 1.186 kg, opening 0-0.100 m, TCP ~0.15 m
  past the flange), primitive geometry. The root body `right_gripper` is the F/T sensor's child
  side: the `ft_frame` site sits at the flange, so the force/torque sensors measure the wrench the
  arm transmits into everything below the flange (gripper + held tool), as a flange F/T would.
  Width control: finger joint q_left = q_right = width / 2 (each pad's inner face sits q from the
  centre plane); one position actuator drives the left finger, an equality couples the right one
  (the real gripper's fingers are mechanically coupled).
-->
<mujoco model="grav_gripper">
  <actuator>
    <!-- kp in N/m on the half-width; forcerange bounds the grip force per finger (N). -->
    <position name="finger_width" joint="finger_left" ctrllimited="true" ctrlrange="0 0.05" kp="1500" forcelimited="true" forcerange="-60 60"/>
  </actuator>
  <equality>
    <joint name="finger_coupling" joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0" solref="0.005 1"/>
  </equality>
  <asset>
    <material name="grav_body" rgba="0.15 0.16 0.18 1" specular="0.3" shininess="0.3"/>
    <material name="grav_finger" rgba="0.55 0.56 0.6 1" specular="0.3" shininess="0.3"/>
    <material name="grav_pad" rgba="0.1 0.1 0.1 1"/>
  </asset>
  <worldbody>
    <body name="right_gripper" pos="0 0 0" quat="0 0 0 1">
      <site name="ft_frame" pos="0 0 0" size="0.008" rgba="1 0 0 1" type="sphere" group="1"/>
      <inertial pos="0 0 0.045" mass="0.986" diaginertia="0.0022 0.0018 0.0012"/>
      <!-- flange adapter + housing -->
      <geom name="adapter_vis" type="cylinder" pos="0 0 0.01" size="0.042 0.01" material="grav_body" contype="0" conaffinity="0" group="1"/>
      <geom name="housing_vis" type="box" pos="0 0 0.058" size="0.03 0.062 0.038" material="grav_body" contype="0" conaffinity="0" group="1"/>
      <geom name="housing_col" type="box" pos="0 0 0.048" size="0.03 0.062 0.048" contype="1" conaffinity="1" group="0"/>
      <body name="eef" pos="0 0 0.15">
        <site name="grip_site" pos="0 0 0" size="0.005" rgba="1 0 0 0.5" type="sphere" group="1"/>
        <site name="grip_site_cylinder" pos="0 0 0" size="0.002 0.2" rgba="0 1 0 0.3" type="cylinder" group="1"/>
      </body>
      <body name="finger_left_body" pos="0 0 0.096">
        <inertial pos="0 0.008 0.03" mass="0.1" diaginertia="4e-5 4e-5 1e-5"/>
        <joint name="finger_left" type="slide" axis="0 1 0" range="0 0.05" damping="20" armature="0.05" frictionloss="0.2"/>
        <geom name="finger_left_vis" type="box" pos="0 0.011 0.03" size="0.012 0.008 0.03" material="grav_finger" contype="0" conaffinity="0" group="1"/>
        <geom name="finger_left_col" type="box" pos="0 0.011 0.03" size="0.012 0.008 0.03" contype="1" conaffinity="1" group="0" friction="1 0.005 0.0001"/>
        <geom name="finger_left_pad" type="box" pos="0 0.002 0.046" size="0.011 0.002 0.013" material="grav_pad" contype="1" conaffinity="1" group="0" condim="4" friction="1.5 0.02 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"/>
      </body>
      <body name="finger_right_body" pos="0 0 0.096">
        <inertial pos="0 -0.008 0.03" mass="0.1" diaginertia="4e-5 4e-5 1e-5"/>
        <joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.05" damping="20" armature="0.05" frictionloss="0.2"/>
        <geom name="finger_right_vis" type="box" pos="0 -0.011 0.03" size="0.012 0.008 0.03" material="grav_finger" contype="0" conaffinity="0" group="1"/>
        <geom name="finger_right_col" type="box" pos="0 -0.011 0.03" size="0.012 0.008 0.03" contype="1" conaffinity="1" group="0" friction="1 0.005 0.0001"/>
        <geom name="finger_right_pad" type="box" pos="0 -0.002 0.046" size="0.011 0.002 0.013" material="grav_pad" contype="1" conaffinity="1" group="0" condim="4" friction="1.5 0.02 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <force name="force_ee" site="ft_frame"/>
    <torque name="torque_ee" site="ft_frame"/>
  </sensor>
</mujoco>
