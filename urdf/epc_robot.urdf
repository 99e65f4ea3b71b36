<?xml version="1.0"?>
<!--
  epc_robot.urdf: the robot of Jain & Kemp, ICRA 2010 ("Cody", a MEKA A1 arm on a torso lift on an omni base), plain URDF, no meshes.
  Units: metres, radians, kg, N, Nm. Generated once by hand-written tooling; edit this file directly.

  Frames that other nodes rely on:
    base_link        omnidirectional base; origin on the floor at the base centre, x forward, z up.
    torso_link       the paper's torso frame l (x forward, y left, z up), moved by torso_lift_joint
                     (prismatic, +z): 0.70 m above the floor at the lower limit, 1.50 m at the upper.
                     Its origin is at shoulder height, midway between the shoulders (as the released
                     code's kinematics, whose chain starts at the torso frame).
    arm_j0..arm_j6   right arm, arm_link0..arm_link6; the arm is mounted at y = -0.18493 m.
    ft_sensor_link   wrist F/T sensor (ATI Mini40), tool-side face = base of the hook.
    hook_link        the hook (shank + finger bent 90 deg), hook_tip = its working point.
    floor_camera_link / floor_camera_optical_frame   under the base, looking at the floor.
    front_camera_link / front_camera_optical_frame   on the torso; laser_link on laser_tilt_joint.
    Optical frames follow REP-103: z forward (optical axis), x right, y down.

  Arm kinematics source: the Healthcare Robotics Lab's released code for Cody
  (gt-ros-pkg/hrl: hrl_cody_arms/cody_arm_kinematics.py, epc_core's M3HrlRobot), whose right-arm
  KDL chain is, from the torso frame:
      RotY, (0, -0.18493, 0) | RotX, (0, -0.03175, 0) | RotZ, (0.00635, 0, -0.27795)
      RotY, (0, 0, -0.27853) | RotZ | RotY | RotX, (0, 0, -ee_length)
  with ee_length = hook 0.0715 + wrist linkage 0.0135 + F/T sensor 0.04318 = 0.12818 m, and
  "MEKA angle = -KDL angle" for every joint. We fold that sign into the axes, so the URDF joint
  values ARE the MEKA joint angles (and the released joint limits apply unchanged):
      J0 shoulder pitch  axis -y   (+ raises the arm forward)
      J1 shoulder roll   axis -x   (+ swings the right arm out, away from the body)
      J2 upper-arm yaw   axis -z
      J3 elbow           axis -y   (+ flexes the forearm forward/up), 0..144 deg
      J4 wrist roll      axis -z   (about the forearm)
      J5, J6 wrist       axes -y, -x
  J0's axis passes through the torso origin's y line, so putting arm_j0 at y = -0.18493 (where the
  arm is mounted) is the same kinematics as the KDL chain's joint at the torso origin.
  At q = 0 the arm hangs straight down: elbow at (0.00635, -0.21668, -0.27795), wrist at
  (0.00635, -0.21668, -0.55648), hook_tip at (0.00635, -0.21668, -0.68466) in torso_link.

  Hook frame convention (see epc_kinematics::HookOrientation): hook_tip x = the tool/approach axis
  (out of the wrist, towards the mechanism), hook_tip z = the finger direction, y = z cross x.
  At q = 0 the finger points forward (+x of torso_link). Hook UP = hook_tip orientation equal to
  torso_link (approach +x, finger +z); hook LEFT = approach +x, finger +y (Rx(-90 deg)).
  hook_tip sits 0.12818 m beyond the wrist on the tool axis (the released code's end-effector
  point), at the finger's inner face; the finger extends 0.05 m along +z of hook_tip.

  Choices not given by the sources (plausible values, documented guesses):
  - masses/inertias: arm ~6.4 kg total (upper arm 2.3 kg, forearm 1.9 kg incl. actuators, wrist
    0.65 kg, sensor+hook 0.22 kg), torso carriage 8 kg, base 80 kg with its batteries (the inertia scaled from 50 kg), wheels
    1.5 kg.
  - effort limits [40 40 20 20 5 5 5] Nm (MEKA A1 SEA class), velocity 2-3 rad/s.
  - base 0.70 x 0.50 m footprint incl. four 0.15 m radius Mecanum wheels at x = +-0.20 m,
    y = +-0.215 m (a 0.40 m wheelbase: an 80 N pull at the hook's ~1 m height tips the robot
    at no less than twice that force, measured in mock_hardware_core's tests); torso travel 0.80 m at
    0.08 m/s; front camera pitched down 0.45 rad; laser tilt +-0.8 rad.
-->
<robot name="epc_robot">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="wheel_black"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="torso_white"><color rgba="0.85 0.85 0.85 1"/></material>
  <material name="arm_blue"><color rgba="0.2 0.35 0.7 1"/></material>
  <material name="sensor_red"><color rgba="0.7 0.15 0.15 1"/></material>
  <material name="hook_rubber"><color rgba="0.1 0.1 0.1 1"/></material>

  <!-- ===================== omnidirectional base (Segway RMP 50 Omni class) ===================== -->
  <link name="base_link">
    <inertial>
      <origin xyz="-0.01 0 0.32" rpy="0 0 0"/>
      <mass value="80"/>
      <inertia ixx="5.1" ixy="0" ixz="0" iyy="5.8" iyz="0" izz="3.8"/>
    </inertial>
    <visual name="base_body">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.6 0.36 0.2"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision name="base_body">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.6 0.36 0.2"/></geometry>
    </collision>
    <visual name="torso_mast">
      <origin xyz="-0.12 0 0.9" rpy="0 0 0"/>
      <geometry><box size="0.1 0.16 1.1"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision name="torso_mast">
      <origin xyz="-0.12 0 0.9" rpy="0 0 0"/>
      <geometry><box size="0.1 0.16 1.1"/></geometry>
    </collision>
  </link>
  <joint name="wheel_fl_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_fl_link"/>
    <origin xyz="0.2 0.215 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="12"/>
  </joint>
  <link name="wheel_fl_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00905" ixy="0" ixz="0" iyy="0.016875" iyz="0" izz="0.00905"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
    </collision>
  </link>
  <joint name="wheel_fr_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_fr_link"/>
    <origin xyz="0.2 -0.215 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="12"/>
  </joint>
  <link name="wheel_fr_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00905" ixy="0" ixz="0" iyy="0.016875" iyz="0" izz="0.00905"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
    </collision>
  </link>
  <joint name="wheel_rl_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_rl_link"/>
    <origin xyz="-0.2 0.215 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="12"/>
  </joint>
  <link name="wheel_rl_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00905" ixy="0" ixz="0" iyy="0.016875" iyz="0" izz="0.00905"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
    </collision>
  </link>
  <joint name="wheel_rr_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_rr_link"/>
    <origin xyz="-0.2 -0.215 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20" velocity="12"/>
  </joint>
  <link name="wheel_rr_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00905" ixy="0" ixz="0" iyy="0.016875" iyz="0" izz="0.00905"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.15" length="0.07"/></geometry>
    </collision>
  </link>

  <!-- floor-facing camera under the base (with a light ring), looking straight down -->
  <joint name="floor_camera_joint" type="fixed">
    <parent link="base_link"/>
    <child link="floor_camera_link"/>
    <origin xyz="0 0 0.12" rpy="0 1.5707963268 0"/>
  </joint>
  <link name="floor_camera_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6e-05" ixy="0" ixz="0" iyy="4.33333e-05" iyz="0" izz="4.33333e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.06 0.06"/></geometry>
      <material name="sensor_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.06 0.06"/></geometry>
    </collision>
  </link>
  <joint name="floor_camera_optical_joint" type="fixed">
    <parent link="floor_camera_link"/>
    <child link="floor_camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963268 0 -1.5707963268"/>
  </joint>
  <link name="floor_camera_optical_frame"/>

  <!-- ===================== torso: 1-DoF vertical linear actuator ===================== -->
  <!-- torso_link (paper frame l) is 0.70 m above the floor at q = 0 and 1.50 m at the upper limit -->
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="torso_link"/>
    <origin xyz="0 0 0.7" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.8" effort="400" velocity="0.08"/>
  </joint>
  <link name="torso_link">
    <inertial>
      <origin xyz="-0.06 0 0.05" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.166667" ixy="0" ixz="0" iyy="0.133333" iyz="0" izz="0.0866667"/>
    </inertial>
    <visual name="chest">
      <origin xyz="-0.06 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.2 0.3 0.4"/></geometry>
      <material name="torso_white"/>
    </visual>
    <collision name="chest">
      <origin xyz="-0.06 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.2 0.3 0.4"/></geometry>
    </collision>
  </link>

  <!-- calibrated front camera registered with the tilting laser range finder (click UI), pitched
       down 0.45 rad (26 deg): with the torso at its start (the camera 1.40 m up) the 47 deg
       vertical view spans 2-50 deg down, every handle 0.55-1.10 m high from about 1 m away (at
       0.35 rad the lowest ones fell below the image) -->
  <joint name="front_camera_joint" type="fixed">
    <parent link="torso_link"/>
    <child link="front_camera_link"/>
    <origin xyz="0.06 0 0.3" rpy="0 0.45 0"/>
  </joint>
  <link name="front_camera_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.000193333" ixy="0" ixz="0" iyy="5.33333e-05" iyz="0" izz="0.000193333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.1 0.04"/></geometry>
      <material name="sensor_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.1 0.04"/></geometry>
    </collision>
  </link>
  <joint name="front_camera_optical_joint" type="fixed">
    <parent link="front_camera_link"/>
    <child link="front_camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963268 0 -1.5707963268"/>
  </joint>
  <link name="front_camera_optical_frame"/>
  <!-- tilting laser range finder (Hokuyo class), tilted about its y axis to sweep a 3-D cloud -->
  <joint name="laser_tilt_joint" type="revolute">
    <parent link="torso_link"/>
    <child link="laser_link"/>
    <origin xyz="0.07 0 0.24" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="2" velocity="2"/>
  </joint>
  <link name="laser_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="9.86667e-05" ixy="0" ixz="0" iyy="9.86667e-05" iyz="0" izz="6.66667e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.07"/></geometry>
      <material name="sensor_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.07"/></geometry>
    </collision>
  </link>

  <!-- ===================== right arm: MEKA A1 joint layout, released-code KDL chain ===================== -->
  <!-- J0 shoulder pitch: limits [-47.61, 120] deg -->
  <joint name="arm_j0" type="revolute">
    <parent link="torso_link"/>
    <child link="arm_link0"/>
    <origin xyz="0 -0.18493 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.8309512569" upper="2.0943951024" effort="40" velocity="2"/>
  </joint>
  <link name="arm_link0">
    <inertial>
      <origin xyz="0 -0.016 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000645" ixy="0" ixz="0" iyy="0.00081" iyz="0" izz="0.000645"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.016 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0 -0.016 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
    </collision>
  </link>
  <!-- J1 shoulder roll: limits [-20, 122.15] deg -->
  <joint name="arm_j1" type="revolute">
    <parent link="arm_link0"/>
    <child link="arm_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.3490658504" upper="2.1319196813" effort="40" velocity="2"/>
  </joint>
  <link name="arm_link1">
    <inertial>
      <origin xyz="0 -0.03 -0.02" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00068" ixy="0" ixz="0" iyy="0.00082" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.03175 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.08 0.06 0.1"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0 -0.03175 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.08 0.06 0.1"/></geometry>
    </collision>
  </link>
  <!-- J2 upper-arm yaw: limits [-77.5, 77.5] deg -->
  <joint name="arm_j2" type="revolute">
    <parent link="arm_link1"/>
    <child link="arm_link2"/>
    <origin xyz="0 -0.03175 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.3526301703" upper="1.3526301703" effort="20" velocity="2.5"/>
  </joint>
  <link name="arm_link2">
    <inertial>
      <origin xyz="0.003 0 -0.12" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0122044" ixy="0" ixz="0" iyy="0.0122044" iyz="0" izz="0.00232875"/>
    </inertial>
    <visual>
      <origin xyz="0.003 0 -0.13" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.22"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0.003 0 -0.13" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.22"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.00635 0 -0.27795" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0.00635 0 -0.27795" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
    </collision>
  </link>
  <!-- J3 elbow: limits [0, 144] deg -->
  <joint name="arm_j3" type="revolute">
    <parent link="arm_link2"/>
    <child link="arm_link3"/>
    <origin xyz="0.00635 0 -0.27795" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.5132741229" effort="20" velocity="2.5"/>
  </joint>
  <link name="arm_link3">
    <inertial>
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <mass value="1.9"/>
      <inertia ixx="0.00988" ixy="0" ixz="0" iyy="0.00988" iyz="0" izz="0.00152"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.22"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.22"/></geometry>
    </collision>
  </link>
  <!-- J4 wrist roll (forearm axis): limits [-80, 122] deg -->
  <joint name="arm_j4" type="revolute">
    <parent link="arm_link3"/>
    <child link="arm_link4"/>
    <origin xyz="0 0 -0.27853" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.3962634016" upper="2.1293016874" effort="5" velocity="3"/>
  </joint>
  <link name="arm_link4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001525" ixy="0" ixz="0" iyy="0.0001525" iyz="0" izz="0.00018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <!-- J5 wrist: limits [-45, 45] deg -->
  <joint name="arm_j5" type="revolute">
    <parent link="arm_link4"/>
    <child link="arm_link5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7853981634" upper="0.7853981634" effort="5" velocity="3"/>
  </joint>
  <link name="arm_link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="6.83333e-05" ixy="0" ixz="0" iyy="6.83333e-05" iyz="0" izz="8.33333e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.025" length="0.05"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.025" length="0.05"/></geometry>
    </collision>
  </link>
  <!-- J6 wrist: limits [-45, 45] deg -->
  <joint name="arm_j6" type="revolute">
    <parent link="arm_link5"/>
    <child link="arm_link6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.7853981634" upper="0.7853981634" effort="5" velocity="3"/>
  </joint>
  <link name="arm_link6">
    <inertial>
      <origin xyz="0 0 -0.007" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.57156e-05" ixy="0" ixz="0" iyy="2.57156e-05" iyz="0" izz="4.6875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.00675" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.0135"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.00675" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.0135"/></geometry>
    </collision>
  </link>

  <!-- wrist F/T sensor (ATI Mini40 class): frame on the tool-side face = the base of the hook,
       z along the tool axis pointing out of the wrist into the hook (ATI convention) -->
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="arm_link6"/>
    <child link="ft_sensor_link"/>
    <origin xyz="0 0 -0.05668" rpy="3.1415926536 0 0"/>
  </joint>
  <link name="ft_sensor_link">
    <inertial>
      <origin xyz="0 0 -0.02159" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.55376e-05" ixy="0" ixz="0" iyy="2.55376e-05" iyz="0" izz="2e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02159" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.04318"/></geometry>
      <material name="sensor_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02159" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.04318"/></geometry>
    </collision>
  </link>

  <!-- the hook: a rubber-coated finger bent 90 deg. Shank along hook_link +z (tool axis), the bent
       finger along hook_link +x, its inner face at hook_tip. A hooked handle rests against that face within ~1 cm of hook_tip -->
  <joint name="hook_joint" type="fixed">
    <parent link="ft_sensor_link"/>
    <child link="hook_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="hook_link">
    <inertial>
      <origin xyz="0.01 0 0.045" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="6.8e-05" ixy="0" ixz="0" iyy="8e-05" iyz="0" izz="2e-05"/>
    </inertial>
    <visual name="hook_shank">
      <origin xyz="0 0 0.04275" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.0855"/></geometry>
      <material name="hook_rubber"/>
    </visual>
    <collision name="hook_shank">
      <origin xyz="0 0 0.04275" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.0855"/></geometry>
    </collision>
    <visual name="hook_finger">
      <origin xyz="0.029 0 0.0785" rpy="0 0 0"/>
      <geometry><box size="0.042 0.02 0.014"/></geometry>
      <material name="hook_rubber"/>
    </visual>
    <collision name="hook_finger">
      <origin xyz="0.029 0 0.0785" rpy="0 0 0"/>
      <geometry><box size="0.042 0.02 0.014"/></geometry>
    </collision>
  </link>
  <!-- hook_tip: x = tool/approach axis (out of the wrist), z = finger direction, y = z cross x -->
  <joint name="hook_tip_joint" type="fixed">
    <parent link="hook_link"/>
    <child link="hook_tip"/>
    <origin xyz="0 0 0.0715" rpy="3.1415926536 -1.5707963268 0"/>
  </joint>
  <link name="hook_tip"/>
</robot>
