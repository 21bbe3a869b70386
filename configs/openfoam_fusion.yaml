# §4.3 on real CFD (issue 8): the primary ROM learns the OpenFOAM RANS level from the two short
# maneuvers only (20 c/V each), with the Euler ROM's predictions as extra inputs (Eq. 7). The
# RANS plunge harmonic selects the model; the pitch harmonic is the held-out test.
# scripts/openfoam_study.py also trains it without the secondary (high only) and on the two
# 61-c/V RANS chirps (the expensive reference).
name: openfoam_fusion
fusion:
  secondary: openfoam_euler.yaml
data:
  train:
    - folder: ../data/openfoam/rans
      files: [short_*.csv]
  validation:
    - folder: ../data/openfoam/rans
      files: [test_plunge_k018.csv]
  test:
    - folder: ../data/openfoam/rans
      files: [test_pitch_k015.csv]
