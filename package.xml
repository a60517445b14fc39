<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uarm_control</name>
  <version>0.1.0</version>
  <description>Emulated UArm II underactuated-manipulator test rig with computed-torque plus
    H2 / H-infinity / mixed H2/H-infinity / mu-synthesis robust controllers, recording and scoring.</description>
  <maintainer email="dev@uarm-control.invalid">uarm_control developers</maintainer>
  <license>Apache-2.0</license>

  <!-- every ROS package the code imports (uarm_control/, launch/) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- launch/experiment.launch.py, launch/rig.launch.py (the 3-D view of urdf/uarm2.urdf) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz2</exec_depend>

  <!-- every Python dependency by its rosdep key (ros/rosdistro rosdep/python.yaml; *-pip: pip) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-cvxpy-pip</exec_depend>
  <exec_depend>python-control-pip</exec_depend>
  <exec_depend>python-slycot-pip</exec_depend>
  <exec_depend>python3-bokeh-pip</exec_depend>
  <!-- dask and distributed (sweep's Monte-Carlo campaign) have no rosdep key: install them with
       pip install -r requirements-core.txt (README, "In a ROS 2 workspace"), which pins all of the above -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
