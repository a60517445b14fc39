"""Seed 000's experiment on one rig: plant, disturbance, controller and recorder (package uarm_control).

    ros2 launch uarm_control experiment.launch.py law:=mu design_file:=design.json profile:=td1 namespace:=rig2

``ros2 launch uarm_control experiment.launch.py --show-args`` lists the arguments; what each node is
given, and why: ``uarm_control.launching`` (EXPERIMENT_ARGUMENTS, experiment_nodes).
"""
import tempfile
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch_ros.actions import Node

from uarm_control.launching import EXPERIMENT_ARGUMENTS, PACKAGE, experiment_nodes, write_params_file


def _nodes(context):
    """The nodes, once the arguments are known; each node's parameters in a params file of its own."""
    share = Path(get_package_share_directory(PACKAGE))
    directory = Path(tempfile.mkdtemp(prefix="uarm_launch_"))
    actions = []
    for node in experiment_nodes(context.launch_configurations, share):
        namespace = {"namespace": node.namespace} if node.namespace else {}
        actions.append(Node(package=node.package, executable=node.executable, output="screen",
                            parameters=[str(write_params_file(directory, node))],
                            arguments=list(node.arguments), remappings=list(node.remappings), **namespace))
    return actions


def generate_launch_description():
    arguments = [DeclareLaunchArgument(argument.name, default_value=argument.default,
                                       description=argument.description,
                                       **({"choices": list(argument.choices)} if argument.choices else {}))
                 for argument in EXPERIMENT_ARGUMENTS]
    return LaunchDescription([*arguments, OpaqueFunction(function=_nodes)])
