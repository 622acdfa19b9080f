# The default hinge (a Panda unfolds a hinged truss panel), with a sensor boom fixed to
# the satellite above the arm's elbow: the box QP alone swings the elbow 14 mm into it; the
# collision rows keep the arm clear (the elbow's self-motion goes around it).
# predforce run experiments/scenarios/hinge-near-boom.yaml [--set collision_avoidance=false]
description: Panda unfolds a hinged panel under a sensor boom fixed to the satellite (auto)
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
fixed_bodies:
  - {type: capsule, name: boom, from_m: [0.15, 0.14, 0.74], to_m: [0.60, 0.14, 0.74], radius_m: 0.03}
