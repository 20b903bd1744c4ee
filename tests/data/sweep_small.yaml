# A small GR-001 sweep for the tests: 3 goals ahead x 2 to the side around the paper's goal.
name: small
base_problem: ../../problems/gr001_paper.yaml
axes:
  - {field: goal.ahead, values: [0.18, 0.20, 0.22]}
  - {field: goal.side, values: [0.0, 0.02]}
