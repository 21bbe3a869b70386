# Beyond the paper: its §4.3 fusion in the stall range. Secondary: the indicial ROM of
# stall_euler.yaml; primary: beddoes-leishman (trailing-edge separation, vortex shedding) from
# only the two short maneuvers of stall_rans_training.yaml, with the secondary's predictions as
# extra inputs (Eq. 7). Reference: stall_paper.yaml (the expensive level on all eight maneuvers).
name: stall_fusion
fusion:
  secondary: stall_euler.yaml
data:
  dt_s: 4.0e-3
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_rans_training.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_tests.yaml
