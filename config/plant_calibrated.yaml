# The calibrated rig: config/plant.yaml with disturbance_input: motor (docs/assumptions.md, R19),
# its friction, encoder, noise and payload fitted to seed 000's Tables 6-7 (L2 read as deg^2, C6).
# Reproduce: calibrate --tables seed000 --rig BASE.yaml --fit "friction_coulomb[0,2],friction_coulomb[1],
#   friction_static[0,2],encoder_noise,encoder_resolution,payload_mass" --max-evaluations 216 --refine-evaluations 48
#   --output config/plant_calibrated.yaml  (BASE.yaml = config/plant.yaml with disturbance_input: motor)
# Results on it: docs/results.md, *The calibrated rig*.
# uarm_plant fitted by calibrate (tables seed000, loss 0.5031 from 5.384, 265 evaluations, 1374 s):
# friction_coulomb[0,2] = 0.0445428, friction_coulomb[1] = 0.000208154, friction_static[0,2] = 0.00107563, encoder_noise = 3.85862e-06, encoder_resolution = 0.00273165, payload_mass = 0.5
# Use: plant_sim --ros-args --params-file calibrated.yaml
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
    payload_mass: 0.5
    friction_viscous: [0.001, 0.001, 0.001]
    friction_coulomb: [0.0445428161170262, 0.00020815364425182928, 0.0445428161170262]
    friction_static: [0.0010756262866782502, 0.0, 0.0010756262866782502]
    friction_stribeck_velocity: 0.02
    torque_limit: [2.0, 2.0, 2.0]
    amplifier_deadzone: [0.0, 0.0, 0.0]
    command_delay: 0
    actuator_time_constant: 0.0
    disturbance_input: motor
    encoder_resolution: 0.0027316545471812934
    encoder_noise: 3.858615979926441e-06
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
