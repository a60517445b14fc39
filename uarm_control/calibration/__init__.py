"""Calibration of the emulated rig (``calibrate``): fit rig parameters, common to every law, to
recorded runs or to seed 000's Tables 6–8, by rerunning the ROS-free experiment (bit-identical to
the nodes) on candidate rigs. No ROS here."""
