cmake_minimum_required(VERSION 3.16)
project(hmr_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Auth.msg"
  "msg/LineState.msg"
  "msg/LineStateArray.msg"
  "msg/PositionMeasurement.msg"
  "msg/TensionSetpoints.msg"
  "msg/ValveCommand.msg"
  "msg/ValveState.msg"
  "msg/ActuatorState.msg"
  "msg/ActuatorStateArray.msg"
  "msg/DamperState.msg"
  "msg/DamperStateArray.msg"
  "msg/ClampCommand.msg"
  "msg/MotionEstimate.msg"
  "msg/PlantState.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
