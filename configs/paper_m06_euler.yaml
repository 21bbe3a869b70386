# The Euler-level (indicial) ROM of the six chirps at M = 0.6: the secondary of paper_m06_fusion.
name: paper_m06_euler
condition: {mach: 0.6}
data:
  dt_s: 5.0e-4            # V doubles at M = 0.6: half the step keeps the same semichords per step
  train:
    - model: indicial
      maneuvers: maneuvers/paper_training.yaml
  validation:
    - model: indicial
      maneuvers: maneuvers/quickstart_validation.yaml
  test:
    - model: indicial
      maneuvers: maneuvers/fusion_test_m06.yaml
