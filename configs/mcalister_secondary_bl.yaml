# The stall level as the McAlister study's cheap level: a ROM of the `beddoes-leishman` model (its
# default constants, calibrated on the calibration frames alone) at the wind tunnel's condition
# (M = 0.3, c = 0.61 m), from the chirps of configs/mcalister_secondary.yaml. One of the secondaries
# that "Which secondary" in reports/mcalister.md compares (scripts/mcalister_study.py).
name: mcalister_secondary_bl
condition: {mach: 0.3, chord_m: 0.61}
data:
  dt_s: 4.0e-3            # the primary's step (y~ is sampled on the primary's grid)
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/mcalister_secondary.yaml
  validation:
    - model: beddoes-leishman
      maneuvers:
        - {name: mc_sec_val_pitch, spec: "harmonic-pitch:alpha0_deg=10,amp_deg=10,k=0.1,cycles=3"}
        - {name: mc_sec_val_ramp, spec: "ramp-pitch:alpha0_deg=-5,rate_deg_per_s=20,duration_s=1.5"}
model:                    # configs/stall.yaml's model and training (its comments say why), 300 centres
  memory: [0.5, 1, 2, 4, 8, 16]
  rbf_lags: 0
  n_centers: 300
training:
  width_scale: 1.5
  start_weight: 1.0
  phases:
    - kind: teacher
    - kind: output-error
