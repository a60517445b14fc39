# uarm_plant fitted by calibrate (tables seed000, loss 0.1388 from 3.152, 241 evaluations, 1888 s):
# friction_coulomb[0,2] = 0.000189903, friction_coulomb[1] = 0.00161331, friction_static[0,2] = 0.307203, encoder_noise = 5.71838e-05, encoder_resolution = 0.00127063, payload_mass = 0.46416
# Use: plant_sim --ros-args --params-file calibrated_deg.yaml
uarm_plant:
  ros__parameters:
    model: uarm2
    joint_names: [joint1, joint2, joint3]
    configuration: APA
    brakes_engaged: joint3
    mode: lockstep
    rate_hz: 1000.0
    initial_positions: [0.0, 0.0, 0.0]
    ideal: false
    substeps: 2
    gravity: 0.0
    payload_mass: 0.4641595217714896
    friction_viscous: [0.001, 0.001, 0.001]
    friction_coulomb: [0.00018990277908427752, 0.0016133100766678567, 0.00018990277908427752]
    friction_static: [0.3072026922196301, 0.0, 0.3072026922196301]
    friction_stribeck_velocity: 0.02
    torque_limit: [2.0, 2.0, 2.0]
    amplifier_deadzone: [0.0, 0.0, 0.0]
    command_delay: 0
    actuator_time_constant: 0.0
    disturbance_input: motor
    encoder_resolution: 0.0012706282646828984
    encoder_noise: 5.71837829409987e-05
    noise_seed: 0
    velocity_cutoff_hz: 100.0
    brake_engage_delay: 0.015
    brake_release_delay: 0.01
    max_velocity: 100.0
    max_disturbance: 100.0
    max_command_ratio: 10.0
    watchdog_timeout: 0.05
    republish_period: 0.1
    service_timeout: 5.0
    gil_switch_interval: 0.0001
    wait_for_disturbance: true
