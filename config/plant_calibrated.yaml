# The calibrated rig (issue 20): config/plant.yaml with disturbance_input: motor (docs/assumptions.md, R19),
# identified with physical structure from seed 000's Tables 6-7 (L2 read as deg^2, S1) and its text
# (every run ends at its set-points): one Coulomb level, break-away ratio, Stribeck velocity and viscous
# term for the three identical joint modules, encoder quantum and noise, payload <= 0.1 kg (C2-C2e).
# All seven parameters identified (sensitivity singular values 2.78 ... 0.094, collinearity index 3.12).
# Reproduce (BASE.yaml = config/plant.yaml with disturbance_input: motor; D = design --json D, printed E2):
#   calibrate --tables seed000 --rig BASE.yaml --design-file D --max-evaluations 56 --refine-evaluations 100
#     --slice-points 3 --profile-points 3 --profile-rounds 1 --workers 2 --output pass1.yaml
#   calibrate --tables seed000 --rig pass1.yaml --design-file D --local --refine-evaluations 420
#     --slice-points 3 --profile-points 0 --workers 2 --output config/plant_calibrated.yaml
# Reports: docs/results/calibration_physical_pass1.*, docs/results/calibration_physical_local.*;
# results on it: docs/results.md, *The calibrated rig*.
# uarm_plant fitted by calibrate (tables seed000, loss 0.3496 from 0.3777, 141 evaluations, 1278 s):
# friction_coulomb[0,1,2] = 0.00435127, friction_breakaway_ratio[0,1,2] = 1.55494, friction_stribeck_velocity = 0.00973374, friction_viscous[0,1,2] = 0.000229312, encoder_resolution = 0.000382634, encoder_noise = 0.00039978, payload_mass = 0.0594276
# Use: plant_sim --ros-args --params-file plant_calibrated.yaml
/**/uarm_plant:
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
    payload_mass: 0.05942759007280978
    link_mass_scale: [1.0, 1.0, 1.0]
    link_inertia_scale: [1.0, 1.0, 1.0]
    friction_viscous: [0.0002293115426070498, 0.0002293115426070498, 0.0002293115426070498]
    friction_coulomb: [0.00435126854880079, 0.00435126854880079, 0.00435126854880079]
    friction_static: [0.006765951732573768, 0.006765951732573768, 0.006765951732573768]
    friction_stribeck_velocity: 0.009733736448808015
    torque_limit: [2.0, 2.0, 2.0]
    amplifier_deadzone: [0.0, 0.0, 0.0]
    command_delay: 0
    actuator_time_constant: 0.0
    disturbance_input: motor
    encoder_resolution: 0.00038263398576965287
    encoder_noise: 0.0003997797517556852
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
    kernel: auto
    wait_for_disturbance: true
    strict_lockstep: false
