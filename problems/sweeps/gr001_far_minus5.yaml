# The GR-001 goals of the map that need the flattest, fastest kick: 0.3-0.5 m ahead of the ball, +-0.2 m
# to the side, arriving at -5 deg (5 distances x 7 offsets = 35 kicks). The paper problem's 12 constraint
# samples per phase (on the spline knots), with tightening and refinement when the dense re-check asks.
# Run: pedi-opt sweep problems/sweeps/gr001_far_minus5.yaml -o out/sweeps/gr001_far_minus5 --workers 2
name: gr001_far_minus5
description: GR-001 goals 0.3-0.5 m ahead, +-0.2 m to the side, -5 deg approach
base_problem: ../gr001_paper.yaml
axes:
  - {field: goal.approach_angle, values: [-0.0873]}                    # -5 deg
  - {field: goal.ahead, range: {start: 0.3, stop: 0.5, num: 5}}         # [m] along world x from the ball
  - {field: goal.side, range: {start: -0.2, stop: 0.2, num: 7}}         # [m] along world y from the ball
combine: grid
warm_start: true
retry_cold: true
