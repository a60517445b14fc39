# uarm_plant running seed 001's two-link arm (Chen, Lee & Feng 1994): joints joint1, joint2
# (absolute angles from the upward vertical); the true plant carries the seed's 5 kg load
# against the nominal 10 kg (payload -5 kg). Use: plant_sim --ros-args --params-file config/plant_chen2link.yaml
/**/uarm_plant:
  ros__parameters:
    model: chen2link
    joint_names: [joint1, joint2]
    configuration: AA
    gravity: 9.8
    payload_mass: -5.0
    friction_viscous: [0.0, 0.0]
    friction_coulomb: [0.0, 0.0]
    torque_limit: [1000.0, 1000.0]
    initial_positions: [-2.0, -2.0]   # the seed's q(0)
