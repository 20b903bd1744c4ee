# A small GR-001 sweep for bench/bench_sweep.py: 3 goals ahead x 2 to the side around the paper's goal,
# on the GR-001 map's mesh (32 samples per phase, see problems/sweeps/gr001_goal_map.yaml).
name: small
base_problem: ../../problems/gr001_paper.yaml
set: {motion.samples_per_phase: 32}
axes:
  - {field: goal.ahead, values: [0.18, 0.20, 0.22]}
  - {field: goal.side, values: [0.0, 0.02]}
