# One ROM across flight conditions (issue 17): the viscous level (beddoes-leishman) flown at
# M = 0.2, 0.3, 0.4 and 0.5 (c = 1 m), tested at M = 0.35, 0.45 and 0.55, none of them trained on.
# What each multi-condition setting below gains, and the ROM beside single-Mach ROMs trained at
# each test Mach number, is reports/mach.md (scripts/mach_study.py); the inviscid level is
# configs/mach_sweep_euler.yaml.
name: mach_sweep
condition:
  mach: 0.3               # the reference: data.dt_s (1 ms) is the ROM step here, and M_ref of the scheduled inputs
data:
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/mach_training.yaml
      mach: [0.2, 0.3, 0.4, 0.5]
  validation:
    - model: beddoes-leishman
      maneuvers: maneuvers/mach_validation.yaml
      mach: [0.25, 0.5]   # inside and at the end of the trained range; never a test Mach number
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/mach_tests.yaml
      mach: [0.35, 0.45, 0.55]
model:
  with_mach: true
  # one step is the same beta^2 semichords at every M: the attached-flow kernels exp(-b beta^2 s)
  # are then one set of poles, which the linear term of the map can hold
  time_base: compressible
  load_scaling: prandtl-glauert   # the network learns beta CN: one lift slope 2 pi instead of 2 pi / beta
  # M enters through the head, the Gaussians blind to it: the head's weights and bias quadratic in
  # M - M_ref (data at 3 or more Mach numbers). On validation 0.00377, against 0.00412 for Gaussians
  # that see M with the motion's gains scheduled (mach_order 2) and 0.00446 with the linear term
  # quadratic in M as well (linear_order 2; scripts/mach_study.py --set model.linear_order=2)
  mach_rbf: false
  head_order: 2
  n_centers: 300          # for the four Mach numbers' data; 600 scored no better on validation (below)
  # the stall recipe of configs/stall.yaml (input memory in semichords, Gaussians that see the
  # motion alone, the output-error head): validation 0.00412 against 0.00878 for the default
  # recipe (with per-dimension widths, its best then); with it one width per centre scored better
  # than per-dimension widths (0.00446) and 600 centres no better (0.00492). With this recipe M as
  # a plain input (time base physical, no load scaling, mach_order 0) scored 0.00395: reports/mach.md
  memory: [0.5, 1, 2, 4, 8, 16]
  rbf_lags: 0
training:
  width_scale: 1.5
  start_weight: 1.0
  phases:
    - kind: teacher
    - kind: output-error
