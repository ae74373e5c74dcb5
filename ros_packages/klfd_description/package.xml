<?xml version="1.0"?>
<package format="3">
  <name>klfd_description</name>
  <version>0.1.0</version>
  <description>
    The KUKA LBR iiwa arm with the KLfD workstation's tools (spoon, block
    holder) as recorded in the demonstration files' /robot_description:
    visual meshes and the URDF of each tool.
  </description>
  <maintainer email="klfd@example.org">KLfD workstation</maintainer>
  <license>BSD-2-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
