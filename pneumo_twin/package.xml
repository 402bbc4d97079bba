<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pneumo_twin</name>
  <version>0.1.0</version>
  <description>Digital twin of pneumatic actuators over ROS 2 Jazzy: physics, nodes and assessment tools.</description>
  <maintainer email="dev@pneumo-twin.invalid">pneumo-twin developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages the nodes and the bag tools import -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>pneumo_msgs</exec_depend>
  <!-- Python packages imported at run time (versions pinned in requirements.lock) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-mcap-ros2-support</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <!-- hmi_bridge: websockets (rosdep python3-websockets) and foxglove-websocket (PyPI only,
       pinned in requirements.lock) -->
  <exec_depend>python3-websockets</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
