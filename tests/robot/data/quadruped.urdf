<?xml version="1.0"?>
<robot name="quad">
  <link name="trunk"><inertial><origin xyz="0.02 0 0.01"/><mass value="20"/><inertia ixx="0.3" ixy="0" ixz="0" iyy="0.8" iyz="0" izz="0.9"/></inertial></link>
  <link name="lf_hip"><inertial><origin xyz="0 0.05 0"/><mass value="1.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="lf_haa" type="revolute"><parent link="trunk"/><child link="lf_hip"/><origin xyz="0.35 0.2 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.8" upper="0.8" effort="40" velocity="10"/></joint>
  <link name="lf_thigh"><inertial><origin xyz="0 0 -0.12"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <joint name="lf_hfe" type="revolute"><parent link="lf_hip"/><child link="lf_thigh"/><origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="60" velocity="10"/></joint>
  <link name="lf_shank"><inertial><origin xyz="0 0 -0.11"/><mass value="0.4"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0002"/></inertial></link>
  <joint name="lf_kfe" type="revolute"><parent link="lf_thigh"/><child link="lf_shank"/><origin xyz="0 0 -0.25" rpy="0 0.1 0"/><axis xyz="0 1 0"/><limit lower="-2.6" upper="-0.1" effort="80" velocity="10"/></joint>
  <link name="lf_foot"/>
  <joint name="lf_foot_fixed" type="fixed"><parent link="lf_shank"/><child link="lf_foot"/><origin xyz="0 0 -0.25"/></joint>
  <link name="rf_hip"><inertial><origin xyz="0 -0.05 0"/><mass value="1.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="rf_haa" type="revolute"><parent link="trunk"/><child link="rf_hip"/><origin xyz="0.35 -0.2 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.8" upper="0.8" effort="40" velocity="10"/></joint>
  <link name="rf_thigh"><inertial><origin xyz="0 0 -0.12"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <joint name="rf_hfe" type="revolute"><parent link="rf_hip"/><child link="rf_thigh"/><origin xyz="0 -0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="60" velocity="10"/></joint>
  <link name="rf_shank"><inertial><origin xyz="0 0 -0.11"/><mass value="0.4"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0002"/></inertial></link>
  <joint name="rf_kfe" type="revolute"><parent link="rf_thigh"/><child link="rf_shank"/><origin xyz="0 0 -0.25" rpy="0 0.1 0"/><axis xyz="0 1 0"/><limit lower="-2.6" upper="-0.1" effort="80" velocity="10"/></joint>
  <link name="rf_foot"/>
  <joint name="rf_foot_fixed" type="fixed"><parent link="rf_shank"/><child link="rf_foot"/><origin xyz="0 0 -0.25"/></joint>
  <link name="rh_hip"><inertial><origin xyz="0 -0.05 0"/><mass value="1.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="rh_haa" type="revolute"><parent link="trunk"/><child link="rh_hip"/><origin xyz="-0.35 -0.2 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.8" upper="0.8" effort="40" velocity="10"/></joint>
  <link name="rh_thigh"><inertial><origin xyz="0 0 -0.12"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <joint name="rh_hfe" type="revolute"><parent link="rh_hip"/><child link="rh_thigh"/><origin xyz="0 -0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="60" velocity="10"/></joint>
  <link name="rh_shank"><inertial><origin xyz="0 0 -0.11"/><mass value="0.4"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0002"/></inertial></link>
  <joint name="rh_kfe" type="revolute"><parent link="rh_thigh"/><child link="rh_shank"/><origin xyz="0 0 -0.25" rpy="0 0.1 0"/><axis xyz="0 1 0"/><limit lower="-2.6" upper="-0.1" effort="80" velocity="10"/></joint>
  <link name="rh_foot"/>
  <joint name="rh_foot_fixed" type="fixed"><parent link="rh_shank"/><child link="rh_foot"/><origin xyz="0 0 -0.25"/></joint>
  <link name="lh_hip"><inertial><origin xyz="0 0.05 0"/><mass value="1.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="lh_haa" type="revolute"><parent link="trunk"/><child link="lh_hip"/><origin xyz="-0.35 0.2 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.8" upper="0.8" effort="40" velocity="10"/></joint>
  <link name="lh_thigh"><inertial><origin xyz="0 0 -0.12"/><mass value="1.2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <joint name="lh_hfe" type="revolute"><parent link="lh_hip"/><child link="lh_thigh"/><origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="60" velocity="10"/></joint>
  <link name="lh_shank"><inertial><origin xyz="0 0 -0.11"/><mass value="0.4"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0002"/></inertial></link>
  <joint name="lh_kfe" type="revolute"><parent link="lh_thigh"/><child link="lh_shank"/><origin xyz="0 0 -0.25" rpy="0 0.1 0"/><axis xyz="0 1 0"/><limit lower="-2.6" upper="-0.1" effort="80" velocity="10"/></joint>
  <link name="lh_foot"/>
  <joint name="lh_foot_fixed" type="fixed"><parent link="lh_shank"/><child link="lh_foot"/><origin xyz="0 0 -0.25"/></joint>
</robot>
