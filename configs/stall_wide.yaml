# The stall range with a wider training set (issue 15): configs/stall.yaml's validation and test
# motions and model, trained on the fourteen maneuvers of stall_training_wide.yaml instead of eight
# (more rates, mean angles and a fast ramp: the eight left the held-out stall motions under-covered,
# reports/stall.md section 4). M = 0.3, c = 1 m, 4 ms step.
name: stall_wide
data:
  dt_s: 4.0e-3
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_training_wide.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_tests.yaml
