"""Starting the nodes: in this process (lockstep runs of the study and the tests) or as separate
processes (realtime, as with hardware), on ROS domains of their own, with the shipped params files.

- :mod:`.domain` — claiming a ROS domain id nobody else on this machine uses;
- :mod:`.config` — the shipped ``config/*.yaml`` and the experiment parameters they give;
- :mod:`.inprocess` — one lockstep experiment with the real nodes in this process;
- :mod:`.processes` — node processes (console scripts), and one realtime experiment with them.

This layer sits above ``nodes``: it imports rclpy and the node shells; nothing below imports it.
"""
