# The stall ROM in two stages (issue 15): a first ROM of configs/stall.yaml's kind, then a second
# ROM of the same data that takes the first one's free-run prediction y~ among its inputs (Eq. 7,
# fusion with a secondary of the same level). The Gaussians of the second stage see y~, a state of
# the flow that the first stage computes from the motion alone, so the head of each stage is still
# one exact output-error solve. Measured in reports/stall.md (variants cascade*,
# scripts/stall_study.py): two stages of 300 centres score better on validation than one of 600
# and evaluate as many Gaussians per step. A third stage scores better still (variant
# cascade-three) but evaluates 1.5x the Gaussians, and issue 15 keeps prediction as fast as it was.
name: stall_cascade
data: &data
  dt_s: 4.0e-3            # 0.82 semichords a step
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_training_wide.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_tests.yaml
model: &model             # configs/stall.yaml's model (its comments say why), with 300 centres
  memory: [0.5, 1, 2, 4, 8, 16]
  rbf_lags: 0
  n_centers: 300
training: &training       # configs/stall.yaml's training
  width_scale: 1.5
  start_weight: 1.0
  phases:
    - kind: teacher
    - kind: output-error
fusion:
  # the first stage: the same data, model and training, trained first into the run's secondary/
  secondary: {name: stall_cascade_stage1, data: *data, model: *model, training: *training}
  strategy: inputs        # y~ among the inputs: better on validation than learning y - y~ (cascade-residual)
