# The cheap level of the stall-range fusion study: a ROM of `indicial` (attached, inviscid-like
# flow: no separation, no vortex) from the eight stall-range training maneuvers of stall_paper.yaml.
name: stall_euler
data:
  dt_s: 4.0e-3   # the primary's step (stall_paper.yaml): the fused inputs must share it
  train:
    - model: indicial
      maneuvers: maneuvers/stall_training.yaml
  validation:
    - model: indicial
      maneuvers: maneuvers/stall_validation.yaml
  test:
    - model: indicial
      maneuvers: maneuvers/stall_tests.yaml
