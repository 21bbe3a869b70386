# The paper's NARX (no input memory, the RBF on the newest loads and motion) in the stall range
# (trailing-edge separation, leading-edge vortex shedding, up to 19-20 deg), on eight maneuvers:
# the first round's stall ROM, kept for reports/paper.md section 5 and free_vs_teacher.py.
# configs/stall.yaml is the stall ROM to use (input memory: reports/stall.md). M = 0.3, c = 1 m.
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
