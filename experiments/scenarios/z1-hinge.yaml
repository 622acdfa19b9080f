# Bring your own robot: any example-robot-data arm (or urdf: + package_dirs:), with its
# tool frame, the joints to lock and a home configuration by joint name.
name: z1-hinge
description: a Unitree Z1 (example-robot-data, gripper locked) unfolds a 0.1 m hinge
robot:
  example_robot_data: z1
  tool_frame: gripperStator
  locked_joints:
  - jointGripper
  q_home:
    joint1: -0.96
    joint2: 2.22
    joint3: -0.95
    joint4: 0.35
    joint5: -0.07
    joint6: -0.05
path:
  type: hinge
  axis_point:
  - 0.1235
  - -0.1849
  - 0.0212
  axis_direction:
  - 0.0
  - 0.0
  - 1.0
  start_point:
  - 0.1791
  - -0.268
  - 0.0212
  sweep_deg: 90.0
mode: auto
duration_s: 10
