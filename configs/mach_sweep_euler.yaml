# The Mach-sweep ROM of configs/mach_sweep.yaml on the inviscid level (indicial), flown at
# M = 0.2, 0.3, 0.4 and 0.5 (c = 1 m), tested at M = 0.35, 0.45 and 0.55, none of them trained on.
# What each multi-condition setting below gains, and the ROM beside single-Mach ROMs trained at
# each test Mach number, is reports/mach.md (scripts/mach_study.py).
name: mach_sweep_euler
condition:
  mach: 0.3               # the reference: data.dt_s (1 ms) is the ROM step here, and M_ref of the scheduled inputs
data:
  train:
    - model: indicial
      maneuvers: maneuvers/mach_training.yaml
      mach: [0.2, 0.3, 0.4, 0.5]
  validation:
    - model: indicial
      maneuvers: maneuvers/mach_validation.yaml
      mach: [0.25, 0.5]   # inside and at the end of the trained range; never a test Mach number
  test:
    - model: indicial
      maneuvers: maneuvers/mach_tests.yaml
      mach: [0.35, 0.45, 0.55]
model:
  with_mach: true
  # one step is the same beta^2 semichords at every M: the attached-flow kernels exp(-b beta^2 s)
  # are then one set of poles, which the linear term of the map can hold
  time_base: compressible
  load_scaling: prandtl-glauert   # the network learns beta CN: one lift slope 2 pi instead of 2 pi / beta
  mach_order: 2           # the motion's gains quadratic in M - M_ref (needs data at 3 or more Mach numbers)
