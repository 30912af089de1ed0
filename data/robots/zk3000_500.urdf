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
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 1.045" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.2288591161895095" upper="3.2288591161895095" effort="60000" velocity="1.2"/>
  </joint>
  <link name="link_1">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="700"/><inertia ixx="28.5833" ixy="0" ixz="0" iyy="28.5833" iyz="0" izz="28.5833"/></inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0.5 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.2689280275926285" upper="0.3490658503988659" effort="60000" velocity="1.0"/>
  </joint>
  <link name="link_2">
    <inertial><origin xyz="0.65 0 0" rpy="0 0 0"/><mass value="400"/><inertia ixx="64.3333" ixy="0" ixz="0" iyy="64.3333" iyz="0" izz="64.3333"/></inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="1.3 0 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="2.5132741228718345" effort="40000" velocity="1.0"/>
  </joint>
  <link name="link_3">
    <inertial><origin xyz="-0.0275 0.5125 0" rpy="0 0 0"/><mass value="450"/><inertia ixx="48.5119" ixy="0" ixz="0" iyy="48.5119" iyz="0" izz="48.5119"/></inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="-0.055 1.025 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="8000" velocity="1.5"/>
  </joint>
  <link name="link_4">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="150"/><inertia ixx="3.5" ixy="0" ixz="0" iyy="3.5" iyz="0" izz="3.5"/></inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="8000" velocity="1.5"/>
  </joint>
  <link name="link_5">
    <inertial><origin xyz="0 0.145 0" rpy="0 0 0"/><mass value="60"/><inertia ixx="1.6205" ixy="0" ixz="0" iyy="1.6205" iyz="0" izz="1.6205"/></inertial>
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
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="ft_sensor"/><child link="tcp"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
  </joint>
  <link name="tcp">
    <inertial><origin xyz="0 0 -0.2" rpy="0 0 0"/><mass value="200"/><inertia ixx="4" ixy="0" ixz="0" iyy="4" iyz="0" izz="4"/></inertial>
  </link>
  <joint name="tracker_target_joint" type="fixed">
    <parent link="flange"/><child link="tracker_target"/>
    <origin xyz="0.12 0.08 0.3" rpy="0 0 0"/>
  </joint>
  <link name="tracker_target">
  </link>
</robot>
