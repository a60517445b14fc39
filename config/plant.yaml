# uarm_plant: the clean rig of seed 000's experiment (APA, joint 3 braked for phase 1), the
# rig before calibration (study --rig default); the fitted rig is plant_calibrated.yaml.
# Use: plant_sim --ros-args --params-file config/plant.yaml
# Every value and its reason: docs/assumptions.md ("Emulated rig").
/**/uarm_plant:
  ros__parameters:
    model: uarm2
    joint_names: [joint1, joint2, joint3]
    configuration: APA            # joint 2 passive (motor off)
    brakes_engaged: "joint3"      # phase 1 starts with joint 3 locked
    mode: lockstep
    rate_hz: 1000.0
    initial_positions: [0.0, 0.0, 0.0]
    ideal: false
    substeps: 2                   # RK4 substeps per period
    gravity: 0.0                  # horizontal plane
    payload_mass: 0.05            # kg at the tip of link 3, unknown to the controller
    friction_viscous: [0.001, 0.001, 0.001]   # N m s/rad
    friction_coulomb: [0.002, 0.002, 0.002]   # N m (sliding level)
    friction_static: [0.0, 0.0, 0.0]          # N m break-away level (below Coulomb: = Coulomb, no excess)
    friction_stribeck_velocity: 0.02          # rad/s
    torque_limit: [2.0, 2.0, 2.0]             # N m
    amplifier_deadzone: [0.0, 0.0, 0.0]       # N m
    command_delay: 0              # whole periods between the command and the amplifier
    actuator_time_constant: 0.0   # s, first-order torque lag (0: none)
    disturbance_input: external   # external: a torque of its own; motor: added to the command at the amplifier
    encoder_resolution: 0.0001227184630308513 # 2 pi / 51200 rad
    encoder_noise: 0.0            # rad (standard deviation of the reading's noise)
    noise_seed: 0
    velocity_cutoff_hz: 100.0
    brake_engage_delay: 0.015     # s
    brake_release_delay: 0.010    # s
    max_velocity: 100.0           # rad/s: emergency stop beyond (a runaway); /uarm/reset clears it
    max_disturbance: 100.0        # N m: a disturbance entry beyond is rejected as malformed
    max_command_ratio: 10.0       # a command entry beyond 10 x the torque limit is rejected (below: saturated)
    watchdog_timeout: 0.05        # s (realtime mode): zero torque and every brake engaged after this silence
    republish_period: 0.1         # s wall (lockstep)
    service_timeout: 5.0          # s wall
    gil_switch_interval: 0.0001   # s (realtime: the stepping thread gets the interpreter back quickly)
    wait_for_disturbance: true
