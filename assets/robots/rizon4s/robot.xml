<!--
  Flexiv Rizon 4s, built from the published kinematics, limits, masses and torque limits
  (shared/reference/rizon4s.md). Primitive geometry only: capsules sized to the link offsets.
  Joint origins are the URDF's (parent-frame xyz + rpy); rpy (0,0,-pi) is quat "0 0 0 1",
  rpy (0,-pi/2,0) is quat "0.7071068 0 -0.7071068 0" (MuJoCo order w x y z).
  Inertia: a solid cylinder of the link's mass, r = 0.055 m, over the link segment (the stand-in the
  reference allows where full tensors are not at hand).
  Collision geoms (group 0) use contype=2 conaffinity=1: they touch the world and objects but not
  each other, since primitive capsules of non-adjacent links overlap in ordinary poses.
-->
<mujoco model="rizon4s">
  <compiler angle="radian"/>
  <actuator>
    <!-- Torque motors; ctrlrange = published torque limits (robosuite reads the limits from here). -->
    <motor ctrllimited="true" ctrlrange="-123 123" joint="joint1" name="torq_j1"/>
    <motor ctrllimited="true" ctrlrange="-123 123" joint="joint2" name="torq_j2"/>
    <motor ctrllimited="true" ctrlrange="-64 64" joint="joint3" name="torq_j3"/>
    <motor ctrllimited="true" ctrlrange="-64 64" joint="joint4" name="torq_j4"/>
    <motor ctrllimited="true" ctrlrange="-39 39" joint="joint5" name="torq_j5"/>
    <motor ctrllimited="true" ctrlrange="-39 39" joint="joint6" name="torq_j6"/>
    <motor ctrllimited="true" ctrlrange="-39 39" joint="joint7" name="torq_j7"/>
  </actuator>
  <asset>
    <material name="rizon_white" rgba="0.92 0.92 0.93 1" specular="0.3" shininess="0.3"/>
    <material name="rizon_dark" rgba="0.22 0.23 0.25 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="base" pos="0 0 0">
      <camera mode="fixed" name="robotview" pos="1.2 0 0.6" quat="0.653 0.271 0.271 0.653"/>
      <inertial pos="0 0 0.07" mass="2.0" diaginertia="0.01 0.01 0.01"/>
      <geom name="link0_vis" type="cylinder" pos="0 0 0.0775" size="0.07 0.0775" material="rizon_dark" contype="0" conaffinity="0" group="1"/>
      <geom name="link0_col" type="cylinder" pos="0 0 0.0775" size="0.07 0.0775" contype="2" conaffinity="1" group="0"/>
      <body name="link1" pos="0 0 0.155" quat="0 0 0 1">
        <site name="right_center" pos="0 0 0" size="0.01" rgba="1 0.3 0.3 1" group="2"/>
        <inertial pos="0 0.015 0.105" mass="3.596" diaginertia="0.0159 0.0159 0.00544"/>
        <joint name="joint1" type="hinge" axis="0 0 1" range="-2.8798 2.8798" armature="0.3" damping="0.5" frictionloss="0.05"/>
        <geom name="link1_vis" type="capsule" fromto="0 0 0.02 0 0.03 0.21" size="0.06" material="rizon_white" contype="0" conaffinity="0" group="1"/>
        <geom name="link1_col" type="capsule" fromto="0 0 0.02 0 0.03 0.21" size="0.06" contype="2" conaffinity="1" group="0"/>
        <body name="link2" pos="0 0.03 0.21">
          <inertial pos="0 0.0175 0.1025" mass="2.69" diaginertia="0.0115 0.0115 0.00407"/>
          <joint name="joint2" type="hinge" axis="0 1 0" range="-2.3562 2.3562" armature="0.3" damping="0.5" frictionloss="0.05"/>
          <geom name="link2_vis" type="capsule" fromto="0 0 0 0 0.035 0.205" size="0.06" material="rizon_white" contype="0" conaffinity="0" group="1"/>
          <geom name="link2_col" type="capsule" fromto="0 0 0 0 0.035 0.205" size="0.06" contype="2" conaffinity="1" group="0"/>
          <body name="link3" pos="0 0.035 0.205">
            <inertial pos="-0.01 -0.015 0.095" mass="2.354" diaginertia="0.00886 0.00886 0.00356"/>
            <joint name="joint3" type="hinge" axis="0 0 1" range="-3.0543 3.0543" armature="0.15" damping="0.5" frictionloss="0.05"/>
            <geom name="link3_vis" type="capsule" fromto="0 0 0 -0.02 -0.03 0.19" size="0.055" material="rizon_white" contype="0" conaffinity="0" group="1"/>
            <geom name="link3_col" type="capsule" fromto="0 0 0 -0.02 -0.03 0.19" size="0.055" contype="2" conaffinity="1" group="0"/>
            <body name="link4" pos="-0.02 -0.03 0.19" quat="0 0 0 1">
              <inertial pos="-0.01 0.0125 0.0975" mass="2.354" diaginertia="0.00924 0.00924 0.00356"/>
              <joint name="joint4" type="hinge" axis="0 1 0" range="-1.9548 2.7751" armature="0.15" damping="0.5" frictionloss="0.05"/>
              <geom name="link4_vis" type="capsule" fromto="0 0 0 -0.02 0.025 0.195" size="0.05" material="rizon_dark" contype="0" conaffinity="0" group="1"/>
              <geom name="link4_col" type="capsule" fromto="0 0 0 -0.02 0.025 0.195" size="0.05" contype="2" conaffinity="1" group="0"/>
              <body name="link5" pos="-0.02 0.025 0.195" quat="0 0 0 1">
                <inertial pos="0 0.015 0.095" mass="2.31" diaginertia="0.00870 0.00870 0.00349"/>
                <joint name="joint5" type="hinge" axis="0 0 1" range="-3.0543 3.0543" armature="0.08" damping="0.2" frictionloss="0.03"/>
                <geom name="link5_vis" type="capsule" fromto="0 0 0 0 0.03 0.19" size="0.05" material="rizon_white" contype="0" conaffinity="0" group="1"/>
                <geom name="link5_col" type="capsule" fromto="0 0 0 0 0.03 0.19" size="0.05" contype="2" conaffinity="1" group="0"/>
                <body name="link6" pos="0 0.03 0.19">
                  <inertial pos="-0.0075 0.0365 0.055" mass="2.223" diaginertia="0.00700 0.00700 0.00336"/>
                  <joint name="joint6" type="hinge" axis="0 1 0" range="-1.4835 4.6251" armature="0.08" damping="0.2" frictionloss="0.03"/>
                  <geom name="link6_vis" type="capsule" fromto="0 0 0 -0.015 0.073 0.11" size="0.045" material="rizon_white" contype="0" conaffinity="0" group="1"/>
                  <geom name="link6_col" type="capsule" fromto="0 0 0 -0.015 0.073 0.11" size="0.045" contype="2" conaffinity="1" group="0"/>
                  <body name="link7" pos="-0.015 0.073 0.11" quat="0.7071068 0 -0.7071068 0">
                    <inertial pos="0 0 0.062" mass="1.403" diaginertia="0.00286 0.00286 0.00212"/>
                    <joint name="joint7" type="hinge" axis="0 0 1" range="-3.0543 3.0543" armature="0.05" damping="0.1" frictionloss="0.03"/>
                    <geom name="link7_vis" type="cylinder" fromto="0 0 0 0 0 0.124" size="0.045" material="rizon_dark" contype="0" conaffinity="0" group="1"/>
                    <geom name="link7_col" type="cylinder" fromto="0 0 0 0 0 0.124" size="0.045" contype="2" conaffinity="1" group="0"/>
                    <!-- Flange: 0.124 m past joint7 (the 4s's built-in F/T hardware). The gripper attaches here. -->
                    <body name="right_hand" pos="0 0 0.124" quat="0 0 0 1">
                      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
                      <!-- Wrist camera: beside the gripper housing, looking along the tool axis at the fingers. -->
                      <camera mode="fixed" name="eye_in_hand" pos="0.09 0 0.05" quat="0.1132660 0.6979762 0.6979762 0.1132660" fovy="75"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
