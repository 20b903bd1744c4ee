# Talos's reachable goals with a size-5 football: 4 distances x 5 directions x 2 approach angles = 40 kicks.
# A case takes about 20 s (24 samples per phase; 46 s at most): the 40 cases finish in about 7 min with
# 2 workers on 2 cores (docs/sweeps.md), or on a cluster with '--executor dask --scheduler tcp://HOST:PORT'.
# Run: pedi-opt sweep problems/sweeps/talos_goal_map.yaml -o out/sweeps/talos_goal_map
name: talos_goal_map
description: Talos feasibility map over goals 1.5-3.0 m from the ball, +-20 deg, two approach angles
base_problem: ../talos_free_kick.yaml
axes:
  - {field: goal.approach_angle, values: [-0.5, -0.35]}                 # [rad]
  - {field: goal.distance, range: {start: 1.5, stop: 3.0, num: 4}}      # [m] horizontal, from the ball
  - {field: goal.direction, range: {start: -0.349, stop: 0.349, num: 5}}  # [rad] heading from the ball
combine: grid
warm_start: true
retry_cold: true
