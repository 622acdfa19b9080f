# The embedded default: a Panda unfolds a hinged truss panel of a satellite (automatic mode).
description: Panda unfolds a hinged truss panel 90 deg about its hinge (auto)
robot: panda
path:
  type: hinge
  axis_point: [0.40, 0.20, 0.35]
  axis_direction: [0.0, 0.0, 1.0]
  start_point: [0.40, -0.02, 0.35]
  sweep_deg: 90
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 20
dt_s: 0.001
delay_s: 0.0
