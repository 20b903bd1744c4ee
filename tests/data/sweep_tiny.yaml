# Five GR-001 cases for the sweep tests: three goals around the paper's, one whose solve raises
# inside CasADi/IPOPT (an invalid max_iter), and a robot that does not exist. Both failures must
# be recorded as failed with their error, and the sweep must go on.
name: tiny
base_problem: ../../problems/gr001_paper.yaml
combine: zip
axes:
  - {field: goal.ahead, values: [0.20, 0.21, 0.19, 0.20, 0.20]}
  - {field: solver.ipopt.max_iter, values: [500, 500, 500, -1, 500]}
  - {field: robot.name, values: [gr001, gr001, gr001, gr001, no_such_robot]}
