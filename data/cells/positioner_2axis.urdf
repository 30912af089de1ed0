<?xml version="1.0"?>
<!-- A two-axis tilt-and-rotate welding positioner of about 1 t payload (the size class of a
     KUKA DKP-1000 or an IRBP D-type): T = Rx(tilt) Trans(0, 0, 0.20 m) Rz(rotate) above its base.
     The base frame is on the floor; the tilt axis is 0.95 m above it. Masses are stand-ins.
     Collision bodies: two pedestals 1.7 m apart, the tilting beam and rotary drive, a 1.2 m face plate. -->
<robot name="positioner_2axis">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.5"/><mass value="1500"/>
      <inertia ixx="200" ixy="0" ixz="0" iyy="200" iyz="0" izz="150"/></inertial>
    <!-- two pedestals carrying the tilt axis, 1.7 m apart, the table turns between them -->
    <collision name="pedestal_left"><origin xyz="-0.85 0 0.55" rpy="0 0 0"/><geometry><box size="0.30 0.60 1.10"/></geometry></collision>
    <collision name="pedestal_right"><origin xyz="0.85 0 0.55" rpy="0 0 0"/><geometry><box size="0.30 0.60 1.10"/></geometry></collision>
  </link>
  <link name="tilt_link">
    <inertial><origin xyz="0 0 0.1"/><mass value="600"/>
      <inertia ixx="60" ixy="0" ixz="0" iyy="60" iyz="0" izz="90"/></inertial>
    <!-- the tilting beam between the pedestals and the rotary drive under the table -->
    <collision name="tilt_beam"><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.10" length="1.70"/></geometry></collision>
    <collision name="rotary_drive"><origin xyz="0 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.30" length="0.14"/></geometry></collision>
  </link>
  <link name="table_link">
    <inertial><origin xyz="0 0 -0.03"/><mass value="400"/>
      <inertia ixx="40" ixy="0" ixz="0" iyy="40" iyz="0" izz="80"/></inertial>
    <!-- the face plate: 1.2 m across, 60 mm thick, its top face is the table frame -->
    <collision name="face_plate"><origin xyz="0 0 -0.03" rpy="0 0 0"/><geometry><cylinder radius="0.60" length="0.06"/></geometry></collision>
  </link>
  <link name="table"/>
  <joint name="positioner_tilt" type="revolute">
    <parent link="base_link"/><child link="tilt_link"/>
    <origin xyz="0 0 0.95" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.3562" upper="2.3562" effort="20000" velocity="0.5"/>
  </joint>
  <joint name="positioner_rotate" type="revolute">
    <parent link="tilt_link"/><child link="table_link"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="10000" velocity="1.0"/>
  </joint>
  <joint name="table_face" type="fixed">
    <parent link="table_link"/><child link="table"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
