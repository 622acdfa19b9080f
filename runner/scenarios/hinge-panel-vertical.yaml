description: a panel on a horizontal hinge swings 80 deg down; the grasp tilts with it
robot: panda
path:
  type: hinge
  axis_point: [0.45, 0.0, 0.30]
  axis_direction: [0.0, 1.0, 0.0]
  start_point: [0.60, 0.0, 0.30]
  sweep_deg: 80
stiffness_n_per_m: 2000
target_force_n: 10
damping_n_s_per_m: 200
friction_n: 1.0
mode: auto
duration_s: 20
