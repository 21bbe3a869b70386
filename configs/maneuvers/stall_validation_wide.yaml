# Held-out maneuvers for free-run validation across the whole stall envelope: the three of
# stall_validation.yaml (whose Schroeder sweep and plunge peak at 13.5 and 13.6 deg, where the stall
# ROM's errors are small) and three that reach as deep into stall as the training maneuvers of
# stall_training_wide.yaml (up to 20 deg): a slow pitch to 20 deg, a plunge at 13 deg to 16 deg and a
# Schroeder sweep to 17 deg. With the narrow set the kept ROM was a lottery of the seed in Cm: the
# trainer did not prefer the iterates whose moment stall is closer, on the training maneuvers and on
# motions never seen (reports/stall_seeds.md). None of these is a held-out test motion.
maneuvers:
  - {name: stall_val_pitch_2hz, spec: "harmonic-pitch:alpha0_deg=11,amp_deg=7,freq_hz=2,duration_s=1.5"}
  - {name: stall_val_schroeder, spec: "schroeder-pitch:alpha0_deg=9,amp_deg=6,n_freq=6,period_s=1,duration_s=2"}
  - {name: stall_val_plunge_3hz, spec: "harmonic-plunge:alpha0_deg=11,amp_m=0.25,freq_hz=3,duration_s=1.5"}
  - {name: stall_val_pitch_deep, spec: "harmonic-pitch:alpha0_deg=11,amp_deg=9,freq_hz=1.2,duration_s=2"}
  - {name: stall_val_plunge_deep, spec: "harmonic-plunge:alpha0_deg=13,amp_m=0.35,freq_hz=2.5,duration_s=1.6"}
  - {name: stall_val_schroeder_deep, spec: "schroeder-pitch:alpha0_deg=12,amp_deg=7,n_freq=8,period_s=1,duration_s=2"}
