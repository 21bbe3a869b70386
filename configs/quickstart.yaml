# Quickstart: a ROM of the viscous level (beddoes-leishman) from the paper's six training chirps
# (three pitch, three plunge, from alpha = -5, 0, 5 deg; M = 0.3, c = 1 m), validated on held-out
# maneuvers and tested on the paper's four test motions. Everything else: documented defaults.
name: quickstart
data:
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/paper_training.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/quickstart_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/paper_tests.yaml
