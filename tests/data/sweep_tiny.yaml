# Four GR-001 cases for the sweep tests: three goals around the paper's, and a robot that does not
# exist (a case whose solve raises: it must be recorded as failed and the sweep must go on).
name: tiny
base_problem: ../../problems/gr001_paper.yaml
combine: zip
axes:
  - {field: goal.ahead, values: [0.20, 0.21, 0.19, 0.20]}
  - {field: robot.name, values: [gr001, gr001, gr001, no_such_robot]}
