# Ghoreyshi et al. (2013) Fig. 13: the multi-fidelity ROM at M = 0.6 (beddoes-leishman constants
# at M >= 0.5 are unverified), tested on alpha = 5 deg sin(omega t), f = 0.5 Hz.
name: paper_m06_fusion
condition: {mach: 0.6}
fusion:
  secondary: paper_m06_euler.yaml
data:
  dt_s: 5.0e-4
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/paper_rans_training.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/fusion_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/fusion_test_m06.yaml
