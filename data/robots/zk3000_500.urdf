<?xml version="1.0"?>
<!-- ZK3000-500 stand-in: KUKA KR 500 R2830 published geometry, from zk3000_500.mdh.toml.
     Joint frames are the modified-DH frames; KUKA joint signs are the axis directions.
     Masses are plausible stand-ins for a 500 kg-payload arm (about 2.4 t), not data.
     Tool: Omega160-class F/T sensor (56 mm) on the flange, then a 400 mm FSW spindle;
     the TCP is the tip of the pin, 456 mm from the flange along its normal.
     tracker_target: a laser-tracker SMR on a bracket, off the axis of joint 6. -->
<robot name="zk3000_500">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.3" rpy="0 0 0"/><mass value="600"/><inertia ixx="60" ixy="0" ixz="0" iyy="60" iyz="0" izz="60"/></inertial>
    <collision name="base_foot"><origin xyz="0 0 0.25" rpy="0 0 0"/><geometry><box size="1.05 0.95 0.5"/></geometry></collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 1.045" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.2288591161895095" upper="3.2288591161895095" effort="60000" velocity="1.2"/>
  </joint>
  <link name="link_1">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="700"/><inertia ixx="28.5833" ixy="0" ixz="0" iyy="28.5833" iyz="0" izz="28.5833"/></inertial>
    <collision name="carousel"><origin xyz="0.15 0 -0.30" rpy="0 0 0"/><geometry><box size="0.95 0.80 0.49"/></geometry></collision>
    <collision name="shoulder"><origin xyz="0.5 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.30" length="0.62"/></geometry></collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0.5 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.2689280275926285" upper="0.3490658503988659" effort="60000" velocity="1.0"/>
  </joint>
  <link name="link_2">
    <inertial><origin xyz="0.65 0 0" rpy="0 0 0"/><mass value="400"/><inertia ixx="64.3333" ixy="0" ixz="0" iyy="64.3333" iyz="0" izz="64.3333"/></inertial>
    <collision name="upper_arm"><origin xyz="0.65 0 0" rpy="0 1.5707963267948966 0"/><geometry><box size="0.30 0.34 1.0"/></geometry></collision>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="1.3 0 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="2.5132741228718345" effort="40000" velocity="1.0"/>
  </joint>
  <link name="link_3">
    <inertial><origin xyz="-0.0275 0.5125 0" rpy="0 0 0"/><mass value="450"/><inertia ixx="48.5119" ixy="0" ixz="0" iyy="48.5119" iyz="0" izz="48.5119"/></inertial>
    <collision name="elbow"><origin xyz="-0.03 -0.05 0" rpy="0 0 0"/><geometry><box size="0.50 0.60 0.52"/></geometry></collision>
    <collision name="forearm"><origin xyz="-0.055 0.55 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.14" length="0.50"/></geometry></collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="-0.055 1.025 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="8000" velocity="1.5"/>
  </joint>
  <link name="link_4">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="150"/><inertia ixx="3.5" ixy="0" ixz="0" iyy="3.5" iyz="0" izz="3.5"/></inertial>
    <collision name="wrist_housing"><origin xyz="0 0 -0.17" rpy="0 0 0"/><geometry><cylinder radius="0.13" length="0.22"/></geometry></collision>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="8000" velocity="1.5"/>
  </joint>
  <link name="link_5">
    <inertial><origin xyz="0 0.145 0" rpy="0 0 0"/><mass value="60"/><inertia ixx="1.6205" ixy="0" ixz="0" iyy="1.6205" iyz="0" izz="1.6205"/></inertial>
    <collision name="wrist"><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.30"/></geometry></collision>
    <collision name="hand"><origin xyz="0 0.18 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.10" length="0.18"/></geometry></collision>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0 0.29 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="4000" velocity="2.0"/>
  </joint>
  <link name="link_6">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="15"/><inertia ixx="0.35" ixy="0" ixz="0" iyy="0.35" iyz="0" izz="0.35"/></inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="link_6"/><child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="flange">
  </link>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="flange"/><child link="ft_sensor"/>
    <origin xyz="0 0 0.056" rpy="0 0 0"/>
  </joint>
  <link name="ft_sensor">
    <inertial><origin xyz="0 0 0.028" rpy="0 0 0"/><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision name="ft_sensor_body"><origin xyz="0 0 -0.028" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.056"/></geometry></collision>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="ft_sensor"/><child link="tcp"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
  </joint>
  <link name="tcp">
    <inertial><origin xyz="0 0 -0.2" rpy="0 0 0"/><mass value="200"/><inertia ixx="4" ixy="0" ixz="0" iyy="4" iyz="0" izz="4"/></inertial>
    <collision name="spindle_head"><origin xyz="0 0 -0.27" rpy="0 0 0"/><geometry><box size="0.26 0.26 0.26"/></geometry></collision>
    <collision name="tool_holder"><origin xyz="0 0 -0.095" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.09"/></geometry></collision>
    <collision name="tool"><origin xyz="0 0 -0.025" rpy="0 0 0"/><geometry><cylinder radius="0.0125" length="0.05"/></geometry></collision>
  </link>
  <joint name="tracker_target_joint" type="fixed">
    <parent link="flange"/><child link="tracker_target"/>
    <origin xyz="0.12 0.08 0.3" rpy="0 0 0"/>
  </joint>
  <link name="tracker_target">
  </link>
</robot>
