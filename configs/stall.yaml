# Beyond the paper: a ROM of the viscous level in the stall range (trailing-edge separation,
# leading-edge vortex shedding, 18-20 deg), where the data are strongly nonlinear and free-running
# fine-tuning has work to do. M = 0.3, c = 1 m.
name: stall
data:
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_training.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_tests.yaml
