cmake_minimum_required(VERSION 3.8)
project(acrl_msgs)

# The message types of acrl's recordings. Build it in a ROS 2 workspace (colcon build) and
# source the workspace; ros2 bag and rosbag2_py then decode a recording's acrl_msgs topics.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/JointState.msg"
  "msg/EmgSample.msg"
  "msg/Features.msg"
  "msg/Reward.msg"
  "msg/Action.msg"
  "msg/RoleStatus.msg"
  "msg/HumanFeedback.msg"
  "msg/RecordingGap.msg"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
