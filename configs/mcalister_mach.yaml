# The McAlister et al. (1982) NACA 0012 frames across Mach numbers (issue 17): one ROM of the
# measurements at M = 0.068-0.072, 0.184-0.186 and 0.28-0.30 (the calibration frames and the
# low-Mach frames of SPLIT.csv), tested on the low-Mach frames at the Mach numbers in between
# (0.105-0.109 and 0.204-0.279), never trained on. scripts/mach_study.py sets it beside the ROM of the M = 0.3 frames alone
# (reports/mach.md). Settings of configs/mcalister_fusion.yaml's primary, without fusion.
name: mcalister_mach
condition: {mach: 0.3, chord_m: 0.61}
data:
  dt_s: 4.0e-3            # at M = 0.3: 1.3 semichords a step; the same semichords at every Mach number
  outputs: [CL, Cm]
  train:
    - mcalister: calibration
      cycles: 3
      frames: [7019, 7023, 7101, 7108, 7110, 7112, 7117, 7118, 7120, 7202, 7205, 7212, 7214,
               7222, 7300, 7305, 9208, 9213, 9218, 9221, 9223, 10022, 10104, 10108, 10113,
               10118, 10123, 10202, 10207, 10211, 10212, 10221, 10222, 10309, 12102, 14208, 14218]
    - mcalister: low-mach  # M = 0.072 and 0.184 (Re 1e6 and 2.5e6), light and deep stall
      cycles: 3
      frames: [8114, 8116, 8118, 8123, 8203, 13115, 13120, 8220, 8306, 9022, 9101, 9106, 9110, 9118, 12310]
  validation:
    - mcalister: calibration
      cycles: 3
      frames: [7113, 7121, 9214, 9302, 10117, 10204, 10305, 14220]
    - mcalister: low-mach
      cycles: 3
      frames: [8222, 9112]
  test:                   # Mach numbers never trained on
    - mcalister: low-mach
      cycles: 3
      frames: [8210, 8214, 13021, 13107, 9202, 9203, 10101, 12020, 12109, 12208, 12300, 13303, 13308]
model:
  with_mach: true
  # convective: the separation and vortex time scales are semichords; at M <= 0.3 beta >= 0.95, and
  # separated loads do not follow Prandtl-Glauert, so no load scaling
  time_base: convective
  mach_order: 1
  n_centers: 256
  memory: [0.5, 1, 2, 4, 8, 16]
  rbf_lags: 0
training:
  phases:
    - {kind: teacher, epochs: 20}
    - {kind: free, epochs: 8}
