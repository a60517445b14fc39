"""Seed 000's experiment on one rig: plant, disturbance, controller and recorder (package uarm_control).

    ros2 launch uarm_control experiment.launch.py law:=mu design_file:=design.json profile:=td1 namespace:=rig2

``ros2 launch uarm_control experiment.launch.py --show-args`` lists the arguments; what each node is
given, and why: ``uarm_control.launching`` (EXPERIMENT_ARGUMENTS, experiment_nodes).
"""
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch_ros.actions import Node

from uarm_control.launching import EXPERIMENT_ARGUMENTS, PACKAGE, argument_actions, experiment_nodes, node_actions


def _nodes(context):
    """The nodes, once the arguments are known."""
    return node_actions(experiment_nodes(context.launch_configurations, Path(get_package_share_directory(PACKAGE))),
                        Node)


def generate_launch_description():
    return LaunchDescription([*argument_actions(EXPERIMENT_ARGUMENTS, DeclareLaunchArgument),
                              OpaqueFunction(function=_nodes)])
