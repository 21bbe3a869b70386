# Beyond the paper: a ROM of the viscous level in the stall range (trailing-edge separation,
# leading-edge vortex shedding, up to 19-20 deg), where the data are strongly nonlinear and
# free-running fine-tuning has work to do. M = 0.3, c = 1 m.
name: stall
data:
  # 4 ms (0.08 c/V): n = 4 lags then span 16 ms, of the order of the separation and vortex time
  # constants (T_f c/2V ~ 10 ms, T_v c/2V ~ 34 ms); at 1 ms they span a tenth of that
  dt_s: 4.0e-3
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_training.yaml
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_validation.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_tests.yaml
