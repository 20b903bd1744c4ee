# The -15 deg third of the GR-001 goal map (gr001_goal_map.yaml): 10 distances ahead x 7 offsets to the side
# = 70 kicks, all reachable but the 6 far to the left; the sweep of bench/bench_sweep.py (docs/benchmarks.md).
# Goals are on the floor plane at ball height; offsets are from the ball (paper example: 0.20 ahead, 0.02 left).
# Run: pedi-opt sweep problems/sweeps/gr001_goal_map_m15.yaml -o out/sweeps/gr001_goal_map_m15
name: gr001_goal_map_m15
description: GR-001 feasibility map over goals 0.05-0.5 m ahead, +-0.2 m to the side, approach -15 deg
base_problem: ../gr001_paper.yaml
axes:
  - {field: goal.approach_angle, values: [-0.2618]}   # -15 deg
  - {field: goal.ahead, range: {start: 0.05, stop: 0.5, num: 10}}       # [m] along world x from the ball
  - {field: goal.side, range: {start: -0.2, stop: 0.2, num: 7}}         # [m] along world y from the ball
combine: grid
# 32 constraint samples per phase, not the paper problem's 12: with 12 (and 20), goals straight ahead
# of the ball passed the NLP but their ZMP left the sole by up to 0.9 mm between samples in the dense
# re-check (t = 0.52 s, just before the impact), which the mesh refinement then fixed by re-solving
# with 32; starting at 32 solves them once (6 s instead of 13 s for the goal 0.25 m straight ahead).
set: {motion.samples_per_phase: 32}
warm_start: true
retry_cold: true
