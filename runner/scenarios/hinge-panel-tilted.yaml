# The same panel, but the real hinge axis is 3 deg off the design (for model-based runs).
description: hinged panel whose true hinge axis is tilted 3 deg from the design
robot: panda
path:
  type: hinge
  axis_point: [0.40, 0.20, 0.35]
  axis_direction: [0.0, 0.0, 1.0]
  start_point: [0.40, -0.02, 0.35]
  sweep_deg: 90
model_error: {axis_tilt_deg: 3.0}
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: model-based
duration_s: 20
