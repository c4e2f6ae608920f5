<?xml version="1.0"?>
<robot name="tree">
<link name="r"><inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="a"><inertial><origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><mass value="1"/><inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.2" iyz="0" izz="0.25"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="c"/>
<joint name="ja" type="revolute"><parent link="r"/><child link="a"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
<joint name="jb" type="prismatic"><parent link="r"/><child link="b"/><axis xyz="1 1 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/><dynamics damping="0"/></joint>
<joint name="jc" type="fixed"><parent link="a"/><child link="c"/><origin xyz="0 0 1" rpy="0 1.57 0"/></joint>
<!-- comment <a> --><![CDATA[ x ]]>
</robot>
