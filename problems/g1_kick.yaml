# Unitree G1 kicks a size-3 ball 1 m ahead. Right foot kicks, left supports. SI and radians.
name: g1_kick
description: Unitree G1 (example-robot-data), ball r = 0.095 m, m = 0.3 kg, goal 1 m ahead
gravity: 9.81
ball:
  radius: 0.095
  mass: 0.30
  rho: 0.6667
  friction: 0.5
  restitution: 0.75
  position: [0.30, -0.12, 0.095]
goal:
  position: [1.3, 0.0, 0.095]
  approach_angle: -0.3
robot:
  name: g1
  support_foot: [0.0, 0.1185, 0.0]
  waist_at_impact: null
  kicking_toe_start: [0.0897425, -0.087931, 0.0064775]
  impact_model: floating_base
motion:
  kick_duration: {min: 0.25, max: 0.8, initial: 0.5}
  recovery_duration: {min: 0.25, max: 1.0, initial: 0.6}
  control_points: 10
  samples_per_phase: 24
  zmp_margin: 0.01
solver:
  method: nlp
  ipopt: {max_iter: 300}
