"""ament_python package uarm_control (``colcon build`` on a ROS 2 install, ``pip install .`` elsewhere)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "uarm_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["fastdds_localhost.xml", "fastdds_open.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
        (f"share/{PACKAGE}/urdf", sorted(glob("urdf/*.urdf"))),
        (f"share/{PACKAGE}/rviz", sorted(glob("rviz/*.rviz"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uarm_control developers",
    maintainer_email="dev@uarm-control.invalid",
    description="Emulated UArm II rig with computed-torque + robust controllers, recording and scoring",
    license="Apache-2.0",
    python_requires=">=3.11",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"plant_sim = {PACKAGE}.nodes.plant:main",
            f"controller = {PACKAGE}.nodes.controller:main",
            f"disturbance = {PACKAGE}.nodes.disturbance:main",
            f"pd_demo = {PACKAGE}.cli.pd_demo:main",
            f"design = {PACKAGE}.cli.design:main",
            f"recorder = {PACKAGE}.nodes.recorder:main",
            f"score = {PACKAGE}.cli.score:main",
            f"study = {PACKAGE}.cli.study:main",
            f"calibrate = {PACKAGE}.cli.calibrate:main",
            f"sweep = {PACKAGE}.cli.sweep:main",
        ],
    },
)
