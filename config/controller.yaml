# uarm_controller defaults: seed 000's APA experiment (q(0) = 0 -> [30, 20, 10] deg, T1 = 0.5 s,
# T2 = [2.0, 4.0] s, T_f = 5 s). Use: controller --ros-args --params-file config/controller.yaml -p law:=mu
/**/uarm_controller:
  ros__parameters:
    law: ct                      # ct, h2, hinf, h2hinf, mu
    design_file: ""              # design --json PATH; required for the robust laws
    targets_deg: [30.0, 20.0, 10.0]
    autostart: true
    rate_hz: 1000.0
    phase1_duration: 0.5         # T1
    switch_time: 2.0             # T2 start
    phase2_end: 4.0              # T2 end
    final_time: 5.0              # T_f
    brake_settle_time: 0.025     # s of plant time for a brake to act
    coupling_floor: 0.02         # kg m^2, guard on |M_21| in phase 1
    start_after_subscribers: 0   # start only once this many nodes listen to the reference
    hold_after_done: true
    state_timeout: 0.0           # realtime rigs, opt-in (s wall): an alive plant silent this long -> fault; 0 = off
    brake_answer_timeout: 0.0    # opt-in (s wall): a brake call unanswered this long -> fault; 0 = off
    # a dead plant (gone from the ROS graph) always faults the run (phase 255), within ~2 s
