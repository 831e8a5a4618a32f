<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>aux_predictor</name>
  <version>0.2.0</version>
  <description>Prediction of the external variables and the fuel cut-off flag from GPS and a digital map: map matching, forecast, the predictor node and its evaluation.</description>
  <maintainer email="maintainers@users.noreply.auxstack.example">aux-stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>aux_common</exec_depend>
  <exec_depend>aux_truck</exec_depend>
  <exec_depend>aux_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pymap3d</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
