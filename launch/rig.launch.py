"""The rig with its 3-D view: plant, robot_state_publisher (urdf/uarm2.urdf) and RViz (rviz/uarm2.rviz).

    ros2 launch uarm_control rig.launch.py namespace:=rig2 mode:=realtime

The plant only advances when a client commands it (lockstep) or holds still with its brakes on
(realtime, no commands): run ``controller`` or ``pd_demo`` beside it to see the arm move.
``ros2 launch uarm_control rig.launch.py --show-args`` lists the arguments; what each node is
given, and why: ``uarm_control.launching`` (RIG_ARGUMENTS, rig_nodes).
"""
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch_ros.actions import Node

from uarm_control.launching import PACKAGE, RIG_ARGUMENTS, argument_actions, node_actions, rig_nodes


def _nodes(context):
    """The nodes, once the arguments are known."""
    return node_actions(rig_nodes(context.launch_configurations, Path(get_package_share_directory(PACKAGE))), Node)


def generate_launch_description():
    return LaunchDescription([*argument_actions(RIG_ARGUMENTS, DeclareLaunchArgument),
                              OpaqueFunction(function=_nodes)])
