# The paper's Section X example (problems/gr001_paper.yaml) planned for PD servos without the
# feed-forward torques: the only change is motion.zmp_margin 0.006 (the paper problem: 0.002).
# Under `pedi-opt simulate --no-feedforward` (kp 30, kd 0.1) the robot then stays upright and the
# ball lands within 5 % of the distance; 0.005 and less fall or miss by more (docs/simulation.md,
# section "PD only"). With the feed-forward it lands as the paper plan does.
# The paper's Section X example: GR-001 kicks a small rubber ball with its right foot
# 0.20 m ahead and 0.02 m to the left, arriving at -15 deg with no spin.
# Units: SI (m, kg, s) and radians throughout.
name: gr001_paper_pd
description: Cisneros, Yokoi, Yoshida, Section X (eqs 34-41)
gravity: 9.81
ball:
  radius: 0.0243           # r [m]
  mass: 0.010              # m_B [kg]
  rho: 0.4                 # construction coefficient, I_B = rho m r^2
  friction: 0.5            # mu_s, foot-ball static friction
  restitution: 0.74        # e, measured by the paper's ref [23]
  position: [0.09, -0.02, 0.0243]     # P_B0 (eq 37) [m]
goal:
  position: [0.29, 0.0, 0.0243]       # P_G (eq 38) [m]
  approach_angle: -0.2618             # theta_mf [rad]
  angular_velocity: [0.0, 0.0, 0.0]   # omega_f [rad/s]
impact:
  weights: [1.0, 1.0, 1.0]            # goal-attain weights of eq (20)
robot:
  name: gr001
  support_foot: [0.0, 0.0196, 0.0]            # P_S (eq 34) [m]
  waist_at_impact: [-0.0282, 0.0258, 0.145]   # P_C (eq 35) [m]
  kicking_toe_start: [0.03048, -0.0196, 0.0]  # P_RP0 (eq 36) [m]
  kicking_foot_rpy: [0.0, 0.0, 0.0]
  impact_model: fixed_support
motion:
  kick_duration: {min: 0.15, max: 0.6, initial: 0.3}
  recovery_duration: {min: 0.15, max: 0.8, initial: 0.4}
  control_points: 10
  samples_per_phase: 12
  zmp_margin: 0.006              # planned CoP at least 6 mm inside the support sole
solver:
  method: nlp
  ipopt: {max_iter: 500}
