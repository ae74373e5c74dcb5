<?xml version="1.0"?>
<package format="3">
  <name>klfd_msgs</name>
  <version>0.1.0</version>
  <description>
    Message types of the KLfD workstation's demonstration files: teaching
    events (/events) and bean counts (/beans).
  </description>
  <maintainer email="klfd@example.org">KLfD workstation</maintainer>
  <license>MIT</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
