# uarm_plant running seed 004's non-linear flexible joint (Axelsson et al.): joints arm, motor
# (both on the motor side of the gearbox); only the motor is actuated, limited to 20 N m.
# Use: plant_sim --ros-args --params-file config/plant_flexible_joint.yaml
/**/uarm_plant:
  ros__parameters:
    model: flexible_joint
    joint_names: [arm, motor]
    configuration: PA
    gravity: 0.0
    payload_mass: 0.0
    substeps: 4
    friction_viscous: [0.0, 0.0]   # the model's own damper d and motor friction f_m apply
    friction_coulomb: [0.0, 0.0]
    torque_limit: [0.0, 20.0]
