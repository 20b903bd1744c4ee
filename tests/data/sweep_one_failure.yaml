# One case whose solve raises at once (no such robot): exercises an executor end to end in a second.
name: one_failure
base_problem: ../../problems/gr001_paper.yaml
axes:
  - {field: robot.name, values: [no_such_robot]}
