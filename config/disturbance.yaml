# uarm_disturbance defaults: seed 000 eqs. 26-27 on joint 1 during phase 1.
# Use: disturbance --ros-args --params-file config/disturbance.yaml -p profile:=td1
/**/uarm_disturbance:
  ros__parameters:
    profile: none                # none, td1 (eq. 26), td2 (eq. 27)
    joint: joint1
    active_until: 2.0            # s: the switch to phase 2
    time_offset: 0.0             # s: plant time of the experiment's t = 0 (time_origin plant)
    time_origin: plant           # plant (lockstep) or experiment (from the first reference; realtime)
