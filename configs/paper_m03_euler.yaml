# Ghoreyshi et al. (2013) §4.1-4.2: a ROM of the Euler level (here the `indicial` model) from
# the six training chirps at M = 0.3, tested on the paper's four test motions
# (paper RMSE CN / Cm: plunge 0.0027 / 0.0045, ramp 0.004 / 0.0045, pitch 0.5 Hz 0.0069 / 0.0042,
# pitch 2.5 Hz 0.012 / 0.0159).
name: paper_m03_euler
data:
  train:
    - model: indicial
      maneuvers: maneuvers/paper_training.yaml
  validation:
    - model: indicial
      maneuvers: maneuvers/quickstart_validation.yaml
  test:
    - model: indicial
      maneuvers: maneuvers/paper_tests.yaml
