<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rosbag2_interfaces</name>
  <version>0.29.0</version>
  <description>
    The player services of rosbag2's rosbag2_interfaces (Pause, Resume, TogglePaused, IsPaused,
    PlayNext, Seek, SetRate, GetRate, Burst, Stop), their .srv files verbatim from ros2/rosbag2
    (commit 25304dd3, package version 0.29.0; Apache License 2.0), so that `hmr play` offers
    the types a rosbag2 user calls (the same names, so the same type hashes). Vendored: the
    package is not among the ROS 2 wheels this project installs from. Only the player's services;
    the recorder's (Snapshot, SplitBagfile) and Play are not here.
  </description>
  <maintainer email="hmr@example.invalid">hmr project (vendored from the ROS Tooling Working Group's rosbag2)</maintainer>
  <license>Apache License 2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <build_depend>builtin_interfaces</build_depend>

  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
