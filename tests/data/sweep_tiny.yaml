# Five GR-001 cases for the sweep tests: three goals around the paper's, one whose solve stops at
# IPOPT's iteration limit (max_iter 2: a solver failure, 'failed'), and a ball 0.6 m ahead that the
# toe cannot reach ('infeasible', impact_unreachable, no NLP). Both are recorded and the sweep goes on.
name: tiny
base_problem: ../../problems/gr001_paper.yaml
combine: zip
axes:
  - {field: goal.ahead, values: [0.20, 0.21, 0.19, 0.23, 0.20]}
  - {field: solver.ipopt.max_iter, values: [500, 500, 500, 2, 500]}
  - {field: "ball.position[0]", values: [0.09, 0.09, 0.09, 0.09, 0.6]}
