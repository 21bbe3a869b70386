# Ghoreyshi et al. (2013) §4.3: multi-fidelity ROM at M = 0.3. The secondary ROM learns the cheap
# level (indicial, "Euler") from the six chirps; the primary learns the expensive level
# (beddoes-leishman, "RANS") from only the two short maneuvers of Fig. 11, with the secondary's
# predictions as extra inputs (Eq. 7). Test: pitch 0.5 Hz, 10 deg amplitude (Fig. 12).
name: paper_m03_fusion
fusion:
  secondary: paper_m03_euler.yaml
data:
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/paper_rans_training.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/fusion_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/fusion_test_m03.yaml
