# §4.3 on real CFD (issue 8), the secondary: a ROM of the OpenFOAM Euler level's two chirps
# (data/openfoam, written by scripts/openfoam_dataset.py). Its own held-out Euler harmonics
# select and test it; the fusion study then feeds its predictions to the RANS ROM.
name: openfoam_euler
data:
  train:
    - folder: ../data/openfoam/euler
      files: [chirp_*.csv]
  validation:
    - folder: ../data/openfoam/euler
      files: [test_plunge_k018.csv]
  test:
    - folder: ../data/openfoam/euler
      files: [test_pitch_k015.csv]
