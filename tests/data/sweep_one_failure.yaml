# One case without a solution found at once (a ball 0.6 m ahead: the toe cannot reach the impact
# point, no NLP is built): exercises an executor end to end in a second.
name: one_failure
base_problem: ../../problems/gr001_paper.yaml
axes:
  - {field: "ball.position[0]", values: [0.6]}
